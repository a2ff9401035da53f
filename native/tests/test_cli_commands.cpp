// SPDX-License-Identifier: GPL-3.0-or-later
// The coverbal tool's commands, run in process through run_command_line (what main() calls) on files the tests
// write: exit codes, outputs, --progress json, and the README's list of commands and options (so the
// documentation cannot drift from the parser).
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/command.h"
#include "cli_run.h"
#include "cli/labels_csv.h"
#include "motion/bvh.h"
#include "test_support.h"
#include "synthetic_takes.h"

using namespace coverbal;
using namespace coverbal::cli;
using coverbal::testing::Outcome;
using coverbal::testing::run;
using coverbal::testing::TempDir;

namespace {

const std::string kDemoModel = coverbal::testing::source_dir() + "/addon/coverbal/models/demo.cvb";

class CliCommands : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    motion::write_bvh(dir_->file("take.bvh"), coverbal::testing::synthetic_take(10.0, 30.0, 0.0));
    coverbal::testing::write_wav(dir_->file("take.wav"), coverbal::testing::synthetic_speech(10.0, 16000, 5), 16000);
    coverbal::testing::write_wav(dir_->file("empty.wav"), {}, 16000);
  }
  static void TearDownTestSuite() { delete dir_; }
  static TempDir* dir_;
};
TempDir* CliCommands::dir_ = nullptr;

}  // namespace

TEST_F(CliCommands, OverviewAndVersion) {
  const Outcome help = run({"--help"});
  EXPECT_EQ(help.code, kOk);
  for (const auto& c : commands()) EXPECT_NE(help.out.find("  " + c.name + " "), std::string::npos) << c.name;
  EXPECT_EQ(run({}).code, kUsage);
  EXPECT_EQ(run({"--version"}).out, "coverbal " COVERBAL_VERSION "\n");
  const Outcome unknown = run({"bake-everything"});
  EXPECT_EQ(unknown.code, kUsage);
  EXPECT_NE(unknown.err.find("unknown command 'bake-everything'"), std::string::npos);
}

TEST_F(CliCommands, EveryCommandHasHelpAndRefusesUnknownOptions) {
  for (const auto& c : commands()) {
    const Outcome h = run({c.name, "--help"});
    EXPECT_EQ(h.code, kOk) << c.name;
    EXPECT_EQ(h.out.rfind("usage: coverbal " + c.name, 0), 0u) << h.out;
    for (const auto& o : c.options) EXPECT_NE(h.out.find("--" + o.name), std::string::npos) << c.name << " --" << o.name;
    const Outcome bad = run({c.name, "--no-such-option"});
    EXPECT_EQ(bad.code, kUsage) << c.name;
    EXPECT_NE(bad.err.find("unknown option --no-such-option"), std::string::npos) << bad.err;
  }
}

TEST_F(CliCommands, EveryCommandThatReportsProgressTakesTheSameOption) {
  for (const std::string name : {"train", "generate", "features"}) {
    const auto it = std::find_if(commands().begin(), commands().end(), [&](const Command& c) { return c.name == name; });
    ASSERT_NE(it, commands().end()) << name;
    EXPECT_TRUE(std::any_of(it->options.begin(), it->options.end(), [](const OptionSpec& o) { return o.name == "progress"; }))
        << name << " has no --progress";
  }
  const Outcome bad = run({"features", dir_->file("take.wav"), "--progress", "loud"});
  EXPECT_EQ(bad.code, kUsage);
  EXPECT_NE(bad.err.find("--progress must be auto, text, json or none"), std::string::npos) << bad.err;
}

TEST_F(CliCommands, FeaturesWritesCsvAndJsonProgress) {
  const Outcome r = run({"features", dir_->file("take.wav"), "--progress", "json"});
  ASSERT_EQ(r.code, kOk) << r.err;
  std::istringstream csv(r.out);
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("time_s,f0_hz,energy_db,", 0), 0u) << header;
  int rows = 0;
  for (std::string line; std::getline(csv, line) && line[0] != '#';) ++rows;
  EXPECT_EQ(rows, 150);  // 10 s at 15 fps
  std::istringstream err(r.err);
  int progress_lines = 0;
  double last = -1;
  for (std::string line; std::getline(err, line);) {
    const auto j = nlohmann::json::parse(line);
    if (j.contains("progress")) {
      ++progress_lines;
      EXPECT_GE(j["progress"].get<double>(), last);
      last = j["progress"].get<double>();
    } else {
      EXPECT_NE(j.value("log", "").find("features: 150 frames"), std::string::npos) << line;
    }
  }
  EXPECT_GT(progress_lines, 2);
  const Outcome to_file = run({"features", dir_->file("take.wav"), "-o", dir_->file("f.csv"), "-q"});
  EXPECT_EQ(to_file.code, kOk);
  EXPECT_TRUE(to_file.err.empty()) << to_file.err;
  std::ifstream f(dir_->file("f.csv"));
  std::string first;
  std::getline(f, first);
  EXPECT_EQ(first, header);
}

TEST_F(CliCommands, AudioWithoutSamplesIsRefusedByEveryCommand) {
  const Outcome f = run({"features", dir_->file("empty.wav")});
  EXPECT_EQ(f.code, kFailure);
  EXPECT_NE(f.err.find(dir_->file("empty.wav") + ": audio holds no samples"), std::string::npos) << f.err;
  EXPECT_TRUE(f.out.empty());
  const Outcome g = run({"generate", kDemoModel, dir_->file("empty.wav"), "-o", dir_->file("x.bvh")});
  EXPECT_EQ(g.code, kFailure);
  EXPECT_NE(g.err.find(dir_->file("empty.wav") + ": audio holds no samples"), std::string::npos) << g.err;
  EXPECT_FALSE(std::filesystem::exists(dir_->file("x.bvh")));
}

TEST_F(CliCommands, AnnotateAndBvhInfo) {
  const Outcome a = run({"annotate", dir_->file("take.bvh"), "--frames", dir_->file("labels.csv")});
  ASSERT_EQ(a.code, kOk) << a.err;
  EXPECT_NE(a.out.find("150 frames at 15 fps, wrist-height"), std::string::npos) << a.out;
  EXPECT_NE(a.out.find("gesture"), std::string::npos);
  const Outcome s = run({"annotate", dir_->file("take.bvh"), "--scheme", "speed"});
  EXPECT_EQ(s.code, kUsage);
  EXPECT_NE(s.err.find("unknown annotation scheme 'speed'"), std::string::npos) << s.err;
  const Outcome i = run({"bvh-info", dir_->file("take.bvh")});
  ASSERT_EQ(i.code, kOk) << i.err;
  EXPECT_NE(i.out.find("frames: 300"), std::string::npos) << i.out;
  EXPECT_NE(i.out.find("right wrist: RightHand"), std::string::npos) << i.out;
  const Outcome missing = run({"bvh-info", dir_->file("nope.bvh")});
  EXPECT_EQ(missing.code, kFailure);
  EXPECT_NE(missing.err.find(dir_->file("nope.bvh")), std::string::npos);
}

TEST_F(CliCommands, GenerateFromSpeechAndFromAnEditedTrack) {
  const Outcome g = run({"generate", kDemoModel, dir_->file("take.wav"), "-o", dir_->file("g.bvh"), "--fps", "24",
                     "--labels-out", dir_->file("g.csv")});
  ASSERT_EQ(g.code, kOk) << g.err;
  EXPECT_NE(g.out.find("240 frames at 24 fps"), std::string::npos) << g.out;
  EXPECT_EQ(motion::read_bvh(dir_->file("g.bvh")).frames(), 240);
  // The annotation's label track drives generation directly.
  ASSERT_EQ(run({"annotate", dir_->file("take.bvh"), "--frames", dir_->file("track.csv")}).code, kOk);
  const Outcome e = run({"generate", kDemoModel, dir_->file("take.wav"), "--labels-in", dir_->file("track.csv"), "-o",
                     dir_->file("e.bvh")});
  ASSERT_EQ(e.code, kOk) << e.err;
  const Outcome wrong_length = run({"generate", kDemoModel, dir_->file("take.wav"), "--labels-in", dir_->file("g.csv"),
                                "--fps", "30", "-o", dir_->file("w.bvh")});
  EXPECT_EQ(wrong_length.code, kOk) << wrong_length.err;  // g.csv is at the model rate too
  EXPECT_EQ(run({"generate", kDemoModel, "-o", dir_->file("y.bvh")}).code, kUsage);
  EXPECT_EQ(run({"generate", kDemoModel, dir_->file("take.wav"), "-o", dir_->file("y.bvh"), "--fps", "0"}).code, kUsage);
  EXPECT_EQ(run({"generate", kDemoModel, dir_->file("take.wav"), "-o", dir_->file("y.bvh"), "--seed", "-1"}).code, kUsage);
  const Outcome not_model = run({"generate", dir_->file("take.wav"), dir_->file("take.wav"), "-o", dir_->file("y.bvh")});
  EXPECT_EQ(not_model.code, kFailure);
  EXPECT_NE(not_model.err.find(dir_->file("take.wav")), std::string::npos) << not_model.err;
}

TEST_F(CliCommands, GestureAmountShiftsTheSpeechModelsTrack) {
  std::vector<long> gesture_frames;
  for (const char* amount : {"-1", "-0.5", "0", "0.5", "1"}) {
    const std::string labels = dir_->file(std::string("amount") + amount + ".csv");
    const Outcome g = run({"generate", kDemoModel, dir_->file("take.wav"), "-o", dir_->file("a.bvh"), "--labels-out",
                           labels, "--gesture-amount", amount});
    ASSERT_EQ(g.code, kOk) << g.err;
    long n = 0;
    for (int v : read_labels_csv(labels)) n += v > 0;
    gesture_frames.push_back(n);
  }
  for (size_t i = 1; i < gesture_frames.size(); ++i) EXPECT_GE(gesture_frames[i], gesture_frames[i - 1]) << i;
  EXPECT_GT(gesture_frames.back(), gesture_frames.front());
  const Outcome too_much = run({"generate", kDemoModel, dir_->file("take.wav"), "-o", dir_->file("y.bvh"),
                                "--gesture-amount", "1.5"});
  EXPECT_EQ(too_much.code, kUsage);
  EXPECT_NE(too_much.err.find("gesture amount must be a number from -1 to 1"), std::string::npos) << too_much.err;
  ASSERT_EQ(run({"annotate", dir_->file("take.bvh"), "--frames", dir_->file("track2.csv")}).code, kOk);
  EXPECT_EQ(run({"generate", kDemoModel, dir_->file("take.wav"), "--labels-in", dir_->file("track2.csv"), "-o",
                 dir_->file("y.bvh"), "--gesture-amount", "0.5"}).code, kUsage);
}

TEST_F(CliCommands, InfoAndManifoldOfTheDemoModel) {
  const Outcome i = run({"info", kDemoModel});
  ASSERT_EQ(i.code, kOk) << i.err;
  EXPECT_NE(i.out.find("labels: non-gesture gesture"), std::string::npos) << i.out;
  const Outcome j = run({"info", kDemoModel, "--json"});
  ASSERT_EQ(j.code, kOk);
  EXPECT_TRUE(nlohmann::json::parse(j.out).contains("files"));
  const Outcome m = run({"manifold", kDemoModel, "--csv", dir_->file("latent.csv")});
  ASSERT_EQ(m.code, kOk) << m.err;
  std::ifstream csv(dir_->file("latent.csv"));
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, "pc1,pc2,label,take");
  EXPECT_EQ(run({"manifold", kDemoModel}).code, kUsage);
}

TEST_F(CliCommands, TrainWritesAModelTheOtherCommandsRead) {
  const std::string model = dir_->file("tiny.cvb");
  const Outcome t = run({"train", "--take", dir_->file("take.bvh") + ":" + dir_->file("take.wav"), "--latent-dim", "2",
                     "--iterations", "5", "--progress", "json", "-o", model});
  ASSERT_EQ(t.code, kOk) << t.err;
  EXPECT_NE(t.err.find("{\"log\":\"gpdm: 150 frames, D = "), std::string::npos) << t.err;
  EXPECT_NE(t.err.find("dense (by size)"), std::string::npos) << t.err;
  EXPECT_EQ(run({"info", model}).code, kOk);
  EXPECT_EQ(run({"generate", model, dir_->file("take.wav"), "-o", dir_->file("t.bvh")}).code, kOk);
  EXPECT_EQ(run({"train", "-o", model}).code, kUsage);
  EXPECT_EQ(run({"train", "--take", "a.bvh", "-o", model}).code, kUsage);
  EXPECT_EQ(run({"train", "--take", "a.bvh:b.wav", "--inducing", "-5", "-o", model}).code, kUsage);
  const Outcome missing = run({"train", "--take", dir_->file("none.bvh") + ":" + dir_->file("take.wav"), "-o", dir_->file("m.cvb")});
  EXPECT_EQ(missing.code, kFailure);
  EXPECT_NE(missing.err.find(dir_->file("none.bvh")), std::string::npos) << missing.err;
  EXPECT_FALSE(std::filesystem::exists(dir_->file("m.cvb")));
}

#if defined(_WIN32)
// --take BVH:AUDIO with Windows drive letters splits between the files, not at a drive's colon.
TEST_F(CliCommands, TrainTakeSplitsBetweenWindowsPaths) {
  for (const auto& [bvh, audio] : std::vector<std::pair<std::string, std::string>>{
           {"C:\\takes\\a.bvh", "C:\\takes\\a.wav"}, {"d:/x.bvh", "e:/y.wav"}, {"rel.bvh", "C:\\y.wav"},
           {"C:\\x.bvh", "rel.wav"}}) {
    const Outcome r = run({"train", "--take", bvh + ":" + audio, "-o", dir_->file("m.cvb")});
    EXPECT_EQ(r.code, kFailure) << r.err;
    EXPECT_NE(r.err.find(bvh + ": cannot open BVH file"), std::string::npos) << bvh << " | " << r.err;
  }
  EXPECT_EQ(run({"train", "--take", "C:\\only.bvh", "-o", dir_->file("m.cvb")}).code, kUsage);
}
#else
// Elsewhere the last colon splits: "a:/data/a.wav" is the BVH file "a" and the audio "/data/a.wav".
TEST_F(CliCommands, TrainTakeSplitsAtTheLastColon) {
  const Outcome r = run({"train", "--take", dir_->file("none") + ":/data/a.wav", "-o", dir_->file("m.cvb")});
  EXPECT_EQ(r.code, kFailure) << r.err;
  EXPECT_NE(r.err.find(dir_->file("none") + ": cannot open BVH file"), std::string::npos) << r.err;
}
#endif

TEST_F(CliCommands, TrainAugmentsTheSpeechModelAndRefusesBadSpecs) {
  const std::string model = dir_->file("augmented.cvb");
  const std::string take = dir_->file("take.bvh") + ":" + dir_->file("take.wav");
  const Outcome t = run({"train", "--take", take, "--latent-dim", "2", "--iterations", "5", "--augment",
                         "pink:10,speed:0.9", "--augment-seed", "3", "--progress", "json", "-o", model});
  ASSERT_EQ(t.code, kOk) << t.err;
  EXPECT_NE(t.err.find("also seen as pink:10,speed:0.9"), std::string::npos) << t.err;
  const Outcome info = run({"info", model});
  EXPECT_NE(info.out.find("pink:10,speed:0.9"), std::string::npos) << info.out;
  for (const char* bad : {"pink", "room:99", "hum:1", "white:20,,pink:10"}) {
    const Outcome o = run({"train", "--take", take, "--augment", bad, "-o", dir_->file("bad.cvb")});
    EXPECT_EQ(o.code, kUsage) << bad;
    EXPECT_NE(o.err.find("augment"), std::string::npos) << o.err;
  }
  EXPECT_EQ(run({"train", "--take", take, "--augment-seed", "-1", "-o", dir_->file("bad.cvb")}).code, kUsage);
  // A model that keeps this speech half says what that half heard.
  const std::string kept = dir_->file("kept.cvb");
  ASSERT_EQ(run({"train", "--motion-only", dir_->file("take.bvh"), "--keep-speech-from", model, "--latent-dim", "2",
                 "--iterations", "5", "-o", kept}).code, kOk);
  EXPECT_NE(run({"info", kept}).out.find("speech augmentation: pink:10,speed:0.9 (seed 3)"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir_->file("bad.cvb")));
}

// Every `coverbal NAME ... --option` the README shows exists, and every command is in the README.
TEST(CliReadme, DocumentedCommandsAndOptionsExist) {
  std::ifstream in(coverbal::testing::source_dir() + "/README.md");
  ASSERT_TRUE(in) << "README.md not found";
  std::stringstream text;
  text << in.rdbuf();
  const std::string readme = text.str();
  const auto block_start = readme.find("\n```\ncoverbal ");
  ASSERT_NE(block_start, std::string::npos) << "the README's block of coverbal commands";
  const std::string block = readme.substr(block_start + 5, readme.find("```", block_start + 5) - block_start - 5);
  std::set<std::string> documented;
  std::string current;
  std::istringstream lines(block);
  const std::regex command_line(R"(^coverbal ([a-z-]+))"), option(R"(--([a-z][a-z0-9-]*))");
  for (std::string line; std::getline(lines, line);) {
    std::smatch m;
    if (std::regex_search(line, m, command_line)) current = m[1];
    ASSERT_FALSE(current.empty()) << line;
    documented.insert(current);
    const auto it = std::find_if(commands().begin(), commands().end(), [&](const Command& c) { return c.name == current; });
    ASSERT_NE(it, commands().end()) << "README documents coverbal " << current << ", which does not exist";
    for (std::sregex_iterator o(line.begin(), line.end(), option), end; o != end; ++o) {
      const std::string name = (*o)[1];
      EXPECT_TRUE(std::any_of(it->options.begin(), it->options.end(), [&](const OptionSpec& s) { return s.name == name; }))
          << "README: coverbal " << current << " --" << name << " is not an option";
    }
  }
  for (const auto& c : commands()) EXPECT_TRUE(documented.count(c.name)) << "coverbal " << c.name << " is not in the README";
}
