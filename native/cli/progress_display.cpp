// SPDX-License-Identifier: GPL-3.0-or-later
#include "cli/progress_display.h"

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <ostream>

namespace coverbal::cli {
namespace {
std::atomic<bool> g_interrupted{false};
extern "C" void on_signal(int) { g_interrupted.store(true); }

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

ProgressMode parse_progress_mode(const std::string& s) {
  if (s == "auto") return ProgressMode::kAuto;
  if (s == "text") return ProgressMode::kText;
  if (s == "json") return ProgressMode::kJson;
  if (s == "none") return ProgressMode::kNone;
  throw UsageError("--progress must be auto, text, json or none, not '" + s + "'");
}

ProgressMode progress_mode(const Args& args, bool quiet) {
  if (quiet) return ProgressMode::kNone;
  return parse_progress_mode(args.get("progress", "auto"));
}

bool ProgressDisplay::interrupted() { return g_interrupted.load(); }

ProgressDisplay::ProgressDisplay(ProgressMode mode, Io& io) : mode_(mode), io_(io) {
  if (mode_ == ProgressMode::kAuto) mode_ = io_.err_is_terminal ? ProgressMode::kText : ProgressMode::kNone;
  g_interrupted.store(false);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}

ProgressDisplay::~ProgressDisplay() {
  finish();
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
}

Progress ProgressDisplay::sink() {
  return Progress([this](double fraction, const std::string& stage) {
    if (g_interrupted.load()) return false;
    const int permille = fraction < 0 ? -1 : static_cast<int>(fraction * 1000);
    const double t = now_s();
    if (permille == last_permille_ && t - last_time_ < 1.0) return true;
    if (mode_ == ProgressMode::kJson) {
      io_.err << nlohmann::json({{"progress", fraction}, {"stage", stage}}).dump() << "\n" << std::flush;
      last_time_ = t;
    } else if (mode_ == ProgressMode::kText && t - last_time_ > 0.1) {
      const int width = 30, filled = fraction < 0 ? 0 : static_cast<int>(fraction * width);
      std::string bar(static_cast<size_t>(filled), '#');
      bar.resize(width, '.');
      char line[128];
      std::snprintf(line, sizeof line, "\r[%s] %5.1f%% %-40.40s", bar.c_str(), fraction < 0 ? 0.0 : fraction * 100,
                    stage.c_str());
      io_.err << line << std::flush;
      bar_shown_ = true;
      last_time_ = t;
    }
    last_permille_ = permille;
    return true;
  });
}

void ProgressDisplay::log(const std::string& line) {
  if (mode_ == ProgressMode::kJson) {
    io_.err << nlohmann::json({{"log", line}}).dump() << "\n";
  } else if (mode_ == ProgressMode::kText) {
    io_.err << '\r' << line << (line.size() < 80 ? std::string(80 - line.size(), ' ') : std::string()) << "\n";
    bar_shown_ = false;
    last_time_ = 0;
  } else {
    io_.err << line << "\n";
  }
  io_.err.flush();
}

void ProgressDisplay::json(const nlohmann::json& record) {
  if (mode_ != ProgressMode::kJson) return;
  io_.err << record.dump() << "\n" << std::flush;
}

void ProgressDisplay::finish() {
  if (bar_shown_) io_.err << "\n" << std::flush;
  bar_shown_ = false;
}

}  // namespace coverbal::cli
