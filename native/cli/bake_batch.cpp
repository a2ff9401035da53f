// SPDX-License-Identifier: GPL-3.0-or-later
#include "cli/bake_batch.h"

#include <ctime>
#include <filesystem>
#include <map>

namespace coverbal::cli::bake {
namespace fs = std::filesystem;

namespace {

std::string absolute(const std::string& path) { return fs::absolute(fs::path(path)).lexically_normal().string(); }

// The same file for collisions, through symbolic links where the path exists.
std::string identity(const std::string& path) {
  std::error_code ec;
  const fs::path p = fs::weakly_canonical(fs::path(path), ec);
  return ec ? absolute(path) : p.string();
}

}  // namespace

Options parse_options(const Args& args) {
  Options o;
  if (args.positionals().empty()) throw UsageError("expected one or more SCENE.blend files");
  for (const std::string& f : args.positionals()) o.files.push_back(absolute(f));
  o.in_place = args.has("in-place");
  if (args.has("output-dir") == o.in_place) throw UsageError("give exactly one of --output-dir DIR and --in-place");
  if (args.has("output-dir")) {
    if (args.get("output-dir").empty()) throw UsageError("--output-dir needs a folder");
    o.output_dir = absolute(args.get("output-dir"));
  }
  for (const std::string& l : args.all("link")) {
    if (l.empty() || l == ":") throw UsageError("--link needs ARMATURE or ARMATURE:STRIP");
    o.links.push_back(l);
  }
  if (args.has("model")) {
    if (args.get("model").empty()) throw UsageError("--model needs a model file");
    o.model = absolute(args.get("model"));
  }
  if (args.has("seed")) {
    o.seed = args.get_int("seed", 0);
    if (*o.seed < 0) throw UsageError("--seed must be >= 0");
  }
  const long long jobs = args.get_int("jobs", 1);
  if (jobs < 1 || jobs > 256) throw UsageError("--jobs must be between 1 and 256");
  o.jobs = static_cast<int>(jobs);
  if (args.has("report")) {
    if (args.get("report").empty()) throw UsageError("--report needs a file name");
    o.report = absolute(args.get("report"));
  }
  o.blender = args.get("blender", "blender");
  if (o.blender.empty()) throw UsageError("--blender needs a path");
  if (o.blender.find('/') != std::string::npos) o.blender = absolute(o.blender);
  o.progress = progress_mode(args);
  o.force = args.has("force");
  o.timeout_s = args.get_double("timeout", kDefaultTimeoutS);
  if (!(o.timeout_s > 0)) throw UsageError("--timeout must be > 0 seconds");

  std::map<std::string, std::string> inputs, outputs;  // identity -> as given
  for (const std::string& f : o.files) {
    if (!inputs.emplace(identity(f), f).second) throw UsageError(f + " is given twice");
  }
  for (const std::string& f : o.files) {
    const std::string out = output_path(o, f);
    const auto [it, fresh] = outputs.emplace(identity(out), f);
    if (!fresh) throw UsageError(it->second + " and " + f + " would both be saved as " + out);
    if (!o.in_place && identity(out) == identity(f))
      throw UsageError(f + " would be saved over itself (--output-dir is its folder): use --in-place for that");
    if (!o.in_place && inputs.count(identity(out)))
      throw UsageError("the output " + out + " of " + f + " is another input");
  }
  if (!o.report.empty() && (inputs.count(identity(o.report)) || outputs.count(identity(o.report))))
    throw UsageError("--report " + o.report + " is one of the .blend files");
  return o;
}

std::string output_path(const Options& o, const std::string& source) {
  if (o.in_place) return source;
  return (fs::path(o.output_dir) / fs::path(source).filename()).string();
}

std::string temp_path(const std::string& output, const std::string& tag) {
  const fs::path p(output);
  std::string stem = p.filename().string();
  if (stem.size() > 6 && stem.compare(stem.size() - 6, 6, ".blend") == 0) stem.resize(stem.size() - 6);
  return (p.parent_path() / ("." + stem + kTempMark + tag + ".blend")).string();
}

std::vector<std::string> temp_leftovers(const std::string& temp) { return {temp, temp + "@", temp + "1"}; }

std::vector<std::string> driver_arguments(const Options& o) {
  std::vector<std::string> a = {"--serve", "--fd", "3"};
  if (o.in_place) {
    a.push_back("--in-place");
  } else {
    a.insert(a.end(), {"--output-dir", o.output_dir});
  }
  for (const std::string& l : o.links) a.insert(a.end(), {"--link", l});
  if (o.model) a.insert(a.end(), {"--model", *o.model});
  if (o.seed) a.insert(a.end(), {"--seed", std::to_string(*o.seed)});
  if (o.force) a.push_back("--force");
  return a;
}

nlohmann::json failed_file(const std::string& file, const std::string& error, double seconds) {
  return {{"type", "file"},     {"file", file},         {"status", "failed"},
          {"output", nullptr},  {"error", error},       {"warnings", nlohmann::json::array()},
          {"seconds", seconds}, {"links", nlohmann::json::array()}};
}

nlohmann::json summary(const nlohmann::json& files) {
  long ok = 0, failed = 0, skipped = 0, links = 0;
  for (const auto& f : files) {
    const std::string status = f.value("status", "failed");
    (status == "ok" ? ok : status == "skipped" ? skipped : failed) += 1;
    for (const auto& l : f.value("links", nlohmann::json::array()))
      if (l.value("status", "") == "ok") ++links;
  }
  return {{"files", files.size()}, {"ok", ok}, {"failed", failed}, {"skipped", skipped}, {"links", links}};
}

nlohmann::json report(const Options& o, const RunInfo& run, const nlohmann::json& files) {
  nlohmann::json r;
  r["format"] = kReportFormat;
  r["version"] = kReportVersion;
  r["coverbal"] = COVERBAL_VERSION;
  r["blender"] = {{"path", run.blender_path},
                  {"version", run.blender_version ? nlohmann::json(*run.blender_version) : nlohmann::json()}};
  r["started"] = run.started;
  r["seconds"] = run.seconds;
  r["jobs"] = o.jobs;
  r["mode"] = o.in_place ? "in-place" : "output-dir";
  r["output_dir"] = o.in_place ? nlohmann::json() : nlohmann::json(o.output_dir);
  r["options"] = {{"links", o.links},
                  {"model", o.model ? nlohmann::json(*o.model) : nlohmann::json()},
                  {"seed", o.seed ? nlohmann::json(*o.seed) : nlohmann::json()},
                  {"force", o.force}};
  r["summary"] = summary(files);
  r["files"] = files;
  return r;
}

std::string iso_utc(long long unix_seconds) {
  const std::time_t t = static_cast<std::time_t>(unix_seconds);
  std::tm tm{};
#if defined(_WIN32)
  gmtime_s(&tm, &t);
#else
  gmtime_r(&t, &tm);
#endif
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace coverbal::cli::bake
