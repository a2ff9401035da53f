// SPDX-License-Identifier: GPL-3.0-or-later
// coverbal bake's own side, without Blender (the end-to-end tests with Blender are scripts/tests/test_bake_cli.py):
// options and outputs (cli/bake_batch.h), usage errors, a Blender that cannot be found, and the process pool
// against a stand-in "Blender" (a shell script speaking the driver's protocol: a ready record on fd 3, a task per
// line on stdin, a file record per task) that crashes on request, run in process so the sanitizers see the pool.
#if !defined(_WIN32)
#include <sys/stat.h>
#endif

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/bake_batch.h"
#include "cli/command.h"
#include "cli_run.h"
#include "synthetic_takes.h"

using namespace coverbal::cli;
using coverbal::testing::Outcome;
using coverbal::testing::run;
using coverbal::testing::TempDir;
using nlohmann::json;

namespace {

#if !defined(_WIN32)
json read_json(const std::string& path) {
  std::ifstream in(path);
  return json::parse(in);
}
#endif

void touch(const std::string& path) { std::ofstream(path) << "x"; }

#if !defined(_WIN32)
// The driver's protocol in sh: files whose name holds "crash" make it exit 3 without a record.
const char* const kStandIn = R"SH(#!/bin/sh
echo '{"event":"ready","blender":"9.8.7"}' >&3
while IFS= read -r task; do
  file=$(printf '%s' "$task" | sed 's/.*"file":"\([^"]*\)".*/\1/')
  output=$(printf '%s' "$task" | sed 's/.*"output":"\([^"]*\)".*/\1/')
  case "$file" in *crash*) echo "stand-in: crashing on $file"; exit 3;; esac
  echo '{"event":"progress","file":"'"$file"'","stage":"baking"}' >&3
  link='{"type":"link","file":"'"$file"'","scene":"Scene","armature":"Ada","strip":"S","status":"ok","error":null,"warnings":[],"frames":[1,10],"frame_count":10,"gesture_share":0.5,"action":"Ada: S","seed":0,"model":null,"seconds":0.01}'
  echo "$link" >&3
  echo x > "$output"
  echo '{"type":"file","file":"'"$file"'","status":"ok","output":"'"$output"'","error":null,"warnings":[],"seconds":0.02,"links":['"$link"']}' >&3
done
)SH";
#endif

}  // namespace

TEST(CliBake, UsageErrorsStartNothing) {
  TempDir dir;
  const std::string a = dir.file("a.blend"), out = dir.file("out");
  touch(a);
  for (const auto& argv : std::vector<std::vector<std::string>>{
           {"bake"},
           {"bake", a},
           {"bake", a, "--in-place", "--output-dir", out},
           {"bake", a, "--output-dir", out, "--jobs", "0"},
           {"bake", a, a, "--output-dir", out},
           {"bake", a, "--output-dir", dir.path.string()},
           {"bake", a, dir.file("sub/a.blend"), "--output-dir", out},
           {"bake", a, "--output-dir", out, "--report", a},
           {"bake", a, "--output-dir", out, "--timeout", "-1"},
       }) {
    const Outcome r = run(argv);
    EXPECT_EQ(r.code, kUsage) << argv.size() << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << r.err;
  }
}

#if defined(_WIN32)
// The process pool is POSIX only (cli/cmd_bake.cpp): on Windows the command says so and bakes nothing.
TEST(CliBake, SaysItIsNotAvailableOnWindows) {
  TempDir dir;
  const std::string a = dir.file("a.blend");
  touch(a);
  const Outcome r = run({"bake", a, "--output-dir", dir.file("out"), "--progress", "none"});
  EXPECT_EQ(r.code, kFailure);
  EXPECT_NE(r.err.find("not available on Windows"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("out") + "/a.blend"));
}
#else
// POSIX paths: the options of a command that runs on Linux and macOS only.
TEST(CliBake, OptionsAndPaths) {
  const auto specs = [] {
    for (const auto& c : commands())
      if (c.name == "bake") return c.options;
    return std::vector<OptionSpec>{};
  }();
  ASSERT_FALSE(specs.empty());
  const Args args({"/s/a.blend", "rel.blend", "--output-dir", "/o", "--link", "Ada:Take 1", "--seed", "3", "-j", "2"},
                  specs);
  const bake::Options o = bake::parse_options(args);
  EXPECT_EQ(o.files[0], "/s/a.blend");
  EXPECT_TRUE(o.files[1].front() == '/');
  EXPECT_EQ(o.jobs, 2);
  EXPECT_EQ(bake::output_path(o, "/s/a.blend"), "/o/a.blend");
  EXPECT_EQ(bake::temp_path("/o/a.blend", "7-1"), "/o/.a.coverbal-tmp-7-1.blend");
  EXPECT_EQ(bake::temp_leftovers("/o/t.blend"), (std::vector<std::string>{"/o/t.blend", "/o/t.blend@", "/o/t.blend1"}));
  EXPECT_EQ(bake::driver_arguments(o), (std::vector<std::string>{"--serve", "--fd", "3", "--output-dir", "/o", "--link",
                                                                 "Ada:Take 1", "--seed", "3"}));
  const json files = {bake::failed_file("/s/a.blend", "/s/a.blend: no"),
                      {{"status", "ok"}, {"links", {{{"status", "ok"}}, {{"status", "failed"}}}}},
                      {{"status", "skipped"}, {"links", json::array()}}};
  EXPECT_EQ(bake::summary(files), json({{"files", 3}, {"ok", 1}, {"failed", 1}, {"skipped", 1}, {"links", 1}}));
  EXPECT_EQ(bake::iso_utc(0), "1970-01-01T00:00:00Z");
}

TEST(CliBake, ABlenderThatCannotBeFoundFailsEveryFileByName) {
  TempDir dir;
  const std::string a = dir.file("a.blend"), b = dir.file("b.blend"), report = dir.file("r.json");
  touch(a);
  touch(b);
  const Outcome r = run({"bake", a, b, "--output-dir", dir.file("out"), "--report", report, "--blender",
                         dir.file("nothing-here"), "--progress", "none"});
  EXPECT_EQ(r.code, kFailure);
  EXPECT_NE(r.out.find("baked 0, skipped 0, failed 2 of 2 files"), std::string::npos) << r.out;
  const json rep = read_json(report);
  EXPECT_EQ(rep["format"], bake::kReportFormat);
  EXPECT_TRUE(rep["blender"]["version"].is_null());
  for (size_t i = 0; i < 2; ++i) {
    const std::string file = i == 0 ? a : b;
    EXPECT_EQ(rep["files"][i]["file"], file);
    EXPECT_EQ(rep["files"][i]["error"], file + ": cannot start Blender " + dir.file("nothing-here") + ": no such file");
  }
}

TEST(CliBake, PoolBakesWithStandInBlendersAndReplacesOneThatCrashes) {
  TempDir dir;
  const std::string blender = dir.file("blender");
  std::ofstream(blender) << kStandIn;
  ::chmod(blender.c_str(), 0755);
  std::vector<std::string> files;
  for (const char* name : {"a", "b", "crash", "c", "d"}) {
    files.push_back(dir.file(std::string(name) + ".blend"));
    touch(files.back());
  }
  const std::string out = dir.file("out"), report = dir.file("r.json");
  std::vector<std::string> argv = {"bake"};
  argv.insert(argv.end(), files.begin(), files.end());
  argv.insert(argv.end(), {"--output-dir", out, "--jobs", "2", "--report", report, "--blender", blender,
                           "--progress", "json"});
  ::setenv("COVERBAL_ADDON_DIR", COVERBAL_SOURCE_DIR "/addon", 1);  // where the (unused) driver is
  const Outcome r = run(argv);
  ::unsetenv("COVERBAL_ADDON_DIR");
  EXPECT_EQ(r.code, kFailure) << r.err;
  const json rep = read_json(report);
  EXPECT_EQ(rep["blender"]["version"], "9.8.7");
  EXPECT_EQ(rep["jobs"], 2);
  EXPECT_EQ(rep["summary"], json({{"files", 5}, {"ok", 4}, {"failed", 1}, {"skipped", 0}, {"links", 4}}));
  for (size_t i = 0; i < files.size(); ++i) {
    const json& f = rep["files"][i];
    EXPECT_EQ(f["file"], files[i]);
    if (i == 2) {
      EXPECT_EQ(f["status"], "failed");
      const std::string error = f["error"];
      EXPECT_EQ(error.rfind(files[i] + ": Blender stopped (exit code 3) while baking it", 0), 0u) << error;
      EXPECT_NE(error.find("stand-in: crashing on " + files[i]), std::string::npos) << error;
    } else {
      EXPECT_EQ(f["status"], "ok") << f.dump();
      EXPECT_TRUE(std::filesystem::exists(f["output"].get<std::string>()));
    }
  }
  // --progress json: every record on stderr, the summary last
  std::istringstream lines(r.err);
  std::vector<json> records;
  for (std::string line; std::getline(lines, line);) {
    const json j = json::parse(line);  // every line is JSON
    if (j.contains("type")) records.push_back(j);
  }
  ASSERT_FALSE(records.empty());
  EXPECT_EQ(records.back()["type"], "summary");
  EXPECT_EQ(records.back()["report"], report);
  EXPECT_EQ(std::count_if(records.begin(), records.end(), [](const json& j) { return j["type"] == "link"; }), 4);
  EXPECT_EQ(std::count_if(records.begin(), records.end(), [](const json& j) { return j["type"] == "file"; }), 5);
}
#endif  // _WIN32
