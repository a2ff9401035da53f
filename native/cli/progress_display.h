// SPDX-License-Identifier: GPL-3.0-or-later
// Progress for long commands: a bar on a terminal, JSON lines (--progress json) for integrations, or plain
// lines in logs. Ctrl-C (SIGINT/SIGTERM) asks the running call to stop through the Progress sink.
//
// JSON mode writes one object per line on the error stream: {"progress": 0.42, "stage": "..."} when the
// fraction moves (at most every 1/1000, or a second apart), {"log": "..."} for log lines, and whatever else a
// command adds with json() (e.g. coverbal bake's per-file records).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "cli/command.h"
#include "common/progress.h"

namespace coverbal::cli {

enum class ProgressMode { kAuto, kText, kJson, kNone };

// "auto", "text", "json", "none"; throws UsageError otherwise.
ProgressMode parse_progress_mode(const std::string& s);
// The mode of a command's --progress option (default auto); `quiet` (a command's -q) means none.
ProgressMode progress_mode(const Args& args, bool quiet = false);

class ProgressDisplay {
 public:
  ProgressDisplay(ProgressMode mode, Io& io);
  ~ProgressDisplay();
  ProgressDisplay(const ProgressDisplay&) = delete;
  ProgressDisplay& operator=(const ProgressDisplay&) = delete;

  Progress sink();                            // cancels after SIGINT/SIGTERM
  void log(const std::string& line);          // a log line (JSON mode: {"log": ...}; none: still printed)
  void json(const nlohmann::json& record);    // JSON mode only: one record line
  void finish();                              // ends the bar line
  ProgressMode mode() const { return mode_; }
  // True once SIGINT or SIGTERM arrived while a display existed.
  static bool interrupted();

 private:
  ProgressMode mode_;
  Io& io_;
  bool bar_shown_ = false;
  int last_permille_ = -1;
  double last_time_ = 0;
};

}  // namespace coverbal::cli
