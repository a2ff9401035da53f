// SPDX-License-Identifier: GPL-3.0-or-later
// Progress on the command line (cli/progress_display.h): the JSON lines integrations parse, the modes, and
// Ctrl-C turning into a cancel through the progress sink.
#include <csignal>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/progress_display.h"

using namespace coverbal;
using namespace coverbal::cli;

namespace {

std::vector<nlohmann::json> json_lines(const std::string& text) {
  std::vector<nlohmann::json> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(nlohmann::json::parse(line));  // throws if not JSON
  return out;
}

}  // namespace

TEST(CliProgress, JsonModeWritesOneObjectPerLine) {
  std::ostringstream out, err;
  Io io{out, err, false};
  {
    ProgressDisplay d(ProgressMode::kJson, io);
    const Progress p = d.sink();
    p.update(0.0, "reading");
    p.update(0.0, "reading");  // the same fraction again within a second: not repeated
    p.update(0.5, "labelling \"speech\"");
    d.log("a log line");
    d.json({{"file", "a.blend"}, {"status", "ok"}});
    p.sub(0.5, 1.0).update(0.5, "decoding");
  }
  const auto lines = json_lines(err.str());
  ASSERT_EQ(lines.size(), 5u) << err.str();
  EXPECT_EQ(lines[0], (nlohmann::json{{"progress", 0.0}, {"stage", "reading"}}));
  EXPECT_EQ(lines[1]["stage"], "labelling \"speech\"");
  EXPECT_EQ(lines[2], (nlohmann::json{{"log", "a log line"}}));
  EXPECT_EQ(lines[3]["status"], "ok");
  EXPECT_DOUBLE_EQ(lines[4]["progress"].get<double>(), 0.75);
  EXPECT_TRUE(out.str().empty());
}

TEST(CliProgress, AutoIsABarOnlyOnATerminal) {
  std::ostringstream out, err;
  Io pipe{out, err, false}, terminal{out, err, true};
  EXPECT_EQ(ProgressDisplay(ProgressMode::kAuto, pipe).mode(), ProgressMode::kNone);
  EXPECT_EQ(ProgressDisplay(ProgressMode::kAuto, terminal).mode(), ProgressMode::kText);
  {
    ProgressDisplay d(ProgressMode::kNone, pipe);
    d.sink().update(0.5, "quiet");
    d.log("logs still show");
    d.json({{"not", "shown"}});
  }
  EXPECT_EQ(err.str(), "logs still show\n");
  std::ostringstream bar;
  Io tty{out, bar, true};
  {
    ProgressDisplay d(ProgressMode::kText, tty);
    d.sink().update(0.5, "half");
  }
  EXPECT_NE(bar.str().find("] "), std::string::npos);
  EXPECT_NE(bar.str().find("50.0% half"), std::string::npos) << bar.str();
}

TEST(CliProgress, ModeNames) {
  EXPECT_EQ(parse_progress_mode("json"), ProgressMode::kJson);
  EXPECT_EQ(parse_progress_mode("text"), ProgressMode::kText);
  EXPECT_EQ(parse_progress_mode("none"), ProgressMode::kNone);
  EXPECT_EQ(parse_progress_mode("auto"), ProgressMode::kAuto);
  EXPECT_THROW(parse_progress_mode("JSON"), UsageError);
  EXPECT_THROW(parse_progress_mode(""), UsageError);
}

TEST(CliProgress, InterruptCancelsThroughTheSink) {
  std::ostringstream out, err;
  Io io{out, err, false};
  ProgressDisplay d(ProgressMode::kNone, io);
  const Progress p = d.sink();
  p.update(0.1, "working");
  std::raise(SIGINT);  // the display's handler records it; the next progress call cancels
  EXPECT_TRUE(ProgressDisplay::interrupted());
  EXPECT_THROW(p.update(0.2, "working"), Cancelled);
}
