// SPDX-License-Identifier: GPL-3.0-or-later
// coverbal bake SCENE.blend ... (--output-dir DIR | --in-place): batch baking in headless Blenders (docs/batch.md).
//
// N Blender processes (--jobs) each run the add-on's driver (addon/coverbal/blender/batch.py --serve) and bake
// one file after another: this process hands out the files (a JSON line on a Blender's standard input when it
// is free), reads the records it writes on file descriptor 3, keeps the tail of its own output for error
// messages, replaces a Blender that crashed or went silent for --timeout seconds, and writes the report. Ctrl-C
// (SIGINT/SIGTERM) stops every Blender (each runs in its own process group, so the terminal's signal reaches
// only this process) and removes their unfinished temporary saves.
//
// The process pool is POSIX (Linux, macOS). On Windows the command exists and says it is not available there
// yet (docs/platforms.md): the add-on's own Bake All covers the artist there.
#if !defined(_WIN32)
#include <signal.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>
#endif
#if defined(__APPLE__)
#include <mach-o/dyld.h>
#endif

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <deque>
#include <map>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "cli/args.h"
#include "cli/bake_batch.h"
#include "cli/command.h"
#include "cli/process_pool.h"
#include "cli/progress_display.h"
#include "common/atomic_file.h"

#if !defined(_WIN32)
extern char** environ;
#endif

namespace coverbal::cli {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

#if !defined(_WIN32)

constexpr size_t kTailBytes = 6000;      // of a Blender's own output, for messages about it
constexpr double kStopGraceS = 5.0;      // SIGTERM, then SIGKILL
constexpr int kRecordFd = 3;

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The installed add-on, found by Blender itself (its add-on and extension folders), when neither
// COVERBAL_ADDON_DIR nor a build tree says where the driver is.
const char* const kFindInstalledDriver = R"PY(
import os, runpy, sys
import addon_utils, bpy
roots = list(addon_utils.paths())
prefs = getattr(bpy.context.preferences, "extensions", None)
roots += [r.directory for r in getattr(prefs, "repos", ()) if getattr(r, "directory", "")]
for root in roots:
    path = os.path.join(root, "coverbal", "blender", "batch.py")
    if os.path.isfile(path):
        runpy.run_path(path, run_name="__main__")
        break
else:
    print("coverbal bake: Coverbal is not installed in this Blender (looked in %s); install the add-on or set "
          "COVERBAL_ADDON_DIR to the folder holding coverbal/" % ", ".join(roots), file=sys.stderr)
    sys.exit(1)
)PY";

// This program's own file, or empty if the system does not say.
fs::path this_executable() {
  std::error_code ec;
#if defined(__APPLE__)
  char buf[4096];
  uint32_t size = sizeof buf;
  if (_NSGetExecutablePath(buf, &size) != 0) return {};
  const fs::path p = fs::canonical(buf, ec);
#elif defined(_WIN32)
  const fs::path p;
#else
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
#endif
  return ec ? fs::path() : p;
}

bool has_native_module(const fs::path& dir) {
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->path().filename().string().rfind("_coverbal", 0) == 0 && it->path().extension() == ".so") return true;
  return false;
}

struct Driver {
  std::vector<std::string> python;  // --python FILE or --python-expr CODE
  std::string module_dir;           // for COVERBAL_MODULE_DIR (a build tree's module), empty: leave it
  std::string where;                // for messages
};

Driver locate_driver() {
  Driver d;
  const char* env = std::getenv("COVERBAL_ADDON_DIR");
  auto script_in = [](const fs::path& dir) { return dir / "coverbal" / "blender" / "batch.py"; };
  if (env && *env) {
    const fs::path script = script_in(env);
    if (!fs::is_regular_file(script))
      throw UsageError(std::string("COVERBAL_ADDON_DIR=") + env + " holds no coverbal/blender/batch.py");
    d.python = {"--python", fs::absolute(script).string()};
    d.where = "COVERBAL_ADDON_DIR";
    return d;
  }
#ifdef COVERBAL_BUILD_ADDON_DIR
  if (fs::is_regular_file(script_in(COVERBAL_BUILD_ADDON_DIR))) {
    d.python = {"--python", script_in(COVERBAL_BUILD_ADDON_DIR).string()};
    d.where = "the build tree";
    const fs::path exe = this_executable();
    if (!exe.empty() && has_native_module(exe.parent_path())) d.module_dir = exe.parent_path().string();
#ifdef COVERBAL_BUILD_MODULE_DIR
    else if (has_native_module(COVERBAL_BUILD_MODULE_DIR)) d.module_dir = COVERBAL_BUILD_MODULE_DIR;
#endif
    return d;
  }
#endif
  d.python = {"--python-expr", kFindInstalledDriver};
  d.where = "the Coverbal installed in Blender";
  return d;
}

// The executable for `name` (PATH search without a '/'), or an error message.
std::string find_executable(const std::string& name, std::string& error) {
  auto runnable = [](const std::string& p) {
    struct stat st{};
    return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(p.c_str(), X_OK) == 0;
  };
  if (name.find('/') != std::string::npos) {
    if (runnable(name)) return name;
    error = "cannot start Blender " + name + ": " + (fs::exists(name) ? "not an executable file" : "no such file");
    return "";
  }
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "/usr/bin:/bin";
  size_t begin = 0;
  while (begin <= dirs.size()) {
    const size_t end = dirs.find(':', begin);
    const std::string dir = dirs.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
    const std::string candidate = (dir.empty() ? "." : dir) + "/" + name;
    if (runnable(candidate)) return candidate;
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  error = "cannot start Blender: '" + name + "' is not on PATH (give --blender PATH)";
  return "";
}

std::string describe_status(int status) {
  if (WIFEXITED(status)) return "exit code " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    const char* name = strsignal(sig);
    return "killed by signal " + std::to_string(sig) + (name ? std::string(" (") + name + ")" : "");
  }
  return "status " + std::to_string(status);
}

// The last lines of a Blender's output, for a message.
std::string last_lines(const std::string& tail, size_t count = 6) {
  std::string t = tail;
  while (!t.empty() && (t.back() == '\n' || t.back() == ' ')) t.pop_back();
  size_t pos = t.size();
  for (size_t n = 0; n < count && pos != std::string::npos && pos > 0; ++n) pos = t.rfind('\n', pos - 1);
  std::string out = pos == std::string::npos ? t : t.substr(pos + 1);
  for (char& c : out)
    if (c == '\n') c = '|';
  return out.empty() ? "(no output)" : out;
}

void remove_quietly(const std::string& path) {
  std::error_code ec;
  fs::remove(path, ec);
}

// What a Blender of the pool is doing (by its ChildSet id).
struct Baker {
  bool ready = false;
  int task = -1;  // index of the file it bakes, -1 when free
  std::string temp;
  double last_heard = 0, task_start = 0;
  std::string stop_reason;  // set when we stopped it (timeout)
};

class Pool {
 public:
  Pool(const bake::Options& o, std::string blender, Driver driver, ProgressDisplay& display, Io& io)
      : o_(o), blender_(std::move(blender)), driver_(std::move(driver)), display_(display), io_(io),
        results_(o.files.size()), pending_() {
    for (size_t i = 0; i < o.files.size(); ++i) pending_.push_back(static_cast<int>(i));
  }

  // Runs to the end; false when interrupted (every Blender stopped, their temporary files removed).
  bool run() {
    const size_t wanted = std::min<size_t>(static_cast<size_t>(o_.jobs), pending_.size());
    for (size_t k = 0; k < wanted; ++k) spawn();
    while (done_ < results_.size()) {
      if (ProgressDisplay::interrupted()) {
        stop_all();
        return false;
      }
      set_.poll(200, on_record_);
      const double t = now_s();
      for (size_t id = 0; id < bakers_.size(); ++id) {
        Baker& b = bakers_[id];
        if (set_.running(static_cast<int>(id)) && b.stop_reason.empty() && t - b.last_heard > o_.timeout_s) {
          b.stop_reason = b.ready ? "no word from Blender for " + seconds(o_.timeout_s) + " (--timeout)"
                                  : "Blender did not start within " + seconds(o_.timeout_s) + " (--timeout)";
          set_.signal(static_cast<int>(id), SIGKILL);
        }
      }
      reap();
      for (size_t id = 0; id < bakers_.size(); ++id) assign(static_cast<int>(id));
      // No Blender left (each failed to start) while files wait: they fail with the reason.
      if (set_.running_count() == 0 && !pending_.empty() && !ProgressDisplay::interrupted()) {
        if (startup_error_.empty()) {
          spawn();
        } else {
          while (!pending_.empty()) {
            const int i = pending_.front();
            pending_.pop_front();
            finish(i, bake::failed_file(o_.files[static_cast<size_t>(i)], o_.files[static_cast<size_t>(i)] + ": " +
                                                                               startup_error_));
          }
        }
      }
    }
    set_.wait_all(kStopGraceS, on_record_);
    return true;
  }

  const std::vector<json>& results() const { return results_; }
  const std::optional<std::string>& blender_version() const { return blender_version_; }

 private:
  static std::string seconds(double s) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g s", s);
    return buf;
  }

  void spawn() {
    std::vector<std::string> argv = {blender_, "-b", "--factory-startup", "--python-exit-code", "1"};
    argv.insert(argv.end(), driver_.python.begin(), driver_.python.end());
    argv.push_back("--");
    const auto extra = bake::driver_arguments(o_);
    argv.insert(argv.end(), extra.begin(), extra.end());
    std::vector<std::string> env;
    for (char** e = environ; *e; ++e) {
      if (!driver_.module_dir.empty() && std::strncmp(*e, "COVERBAL_MODULE_DIR=", 20) == 0) continue;
      env.emplace_back(*e);
    }
    if (!driver_.module_dir.empty()) {
      const char* given = std::getenv("COVERBAL_MODULE_DIR");
      env.push_back(std::string("COVERBAL_MODULE_DIR=") + (given && *given ? given : driver_.module_dir));
    }
    const int id = set_.start(argv, env);
    bakers_.resize(static_cast<size_t>(id) + 1);
    bakers_[static_cast<size_t>(id)].last_heard = now_s();
  }

  void on_record(int id, const std::string& line) {
    Baker& c = bakers_[static_cast<size_t>(id)];
    json r = json::parse(line, nullptr, false);
    if (r.is_discarded() || !r.is_object()) {
      unreadable_[id] += "[unreadable record] " + line + "\n";
      return;
    }
    c.last_heard = now_s();
    const std::string event = r.value("event", "");
    const std::string type = r.value("type", "");
    if (event == "ready") {
      c.ready = true;
      if (r.contains("blender") && r["blender"].is_string()) blender_version_ = r["blender"].get<std::string>();
    } else if (event == "progress") {
      show_progress(r.value("stage", ""));
    } else if (type == "link") {
      display_.json(r);
    } else if (type == "file" && c.task >= 0) {
      const int i = c.task;
      c.task = -1;
      c.temp.clear();
      finish(i, std::move(r));
    }
  }

  // The bar (text mode on a terminal) or {"progress", "stage"} lines (json); text in a log is a line per file.
  void show_progress(const std::string& stage) {
    if (display_.mode() == ProgressMode::kText && !io_.err_is_terminal) return;
    const double fraction = results_.empty() ? 1.0 : static_cast<double>(done_) / results_.size();
    try {
      sink_.update(fraction, stage);
    } catch (const Cancelled&) {
      // the main loop sees the interrupt
    }
  }

  void finish(int i, json record) {
    const std::string file = o_.files[static_cast<size_t>(i)];
    record["file"] = file;  // the path as this run names it
    results_[static_cast<size_t>(i)] = record;
    ++done_;
    display_.json(record);
    const std::string status = record.value("status", "failed");
    std::string line = "[" + std::to_string(done_) + "/" + std::to_string(results_.size()) + "] " + status + " " +
                       file;
    if (record.contains("output") && record["output"].is_string()) line += " -> " + record["output"].get<std::string>();
    if (record.contains("error") && record["error"].is_string()) {
      const std::string error = record["error"].get<std::string>();  // it starts with the file's name as a rule
      line += ": " + (error.rfind(file + ": ", 0) == 0 ? error.substr(file.size() + 2) : error);
    }
    const size_t baked = static_cast<size_t>(std::count_if(
        record["links"].begin(), record["links"].end(), [](const json& l) { return l.value("status", "") == "ok"; }));
    if (status == "ok") {
      char extra[64];
      std::snprintf(extra, sizeof extra, " (%zu link%s, %.1f s)", baked, baked == 1 ? "" : "s",
                    record.value("seconds", 0.0));
      line += extra;
    }
    if (display_.mode() == ProgressMode::kText || (status == "failed" && display_.mode() == ProgressMode::kNone))
      display_.log(line);
    show_progress(status + " " + fs::path(file).filename().string());
  }

  void assign(int id) {
    Baker& c = bakers_[static_cast<size_t>(id)];
    if (!set_.running(id) || !c.ready || c.task >= 0 || !set_.input_open(id)) return;
    if (pending_.empty()) {
      set_.close_input(id);  // the driver ends at the end of its input
      return;
    }
    const int i = pending_.front();
    pending_.pop_front();
    const std::string& file = o_.files[static_cast<size_t>(i)];
    const std::string output = bake::output_path(o_, file);
    c.task = i;
    c.temp = bake::temp_path(output, std::to_string(::getpid()) + "-" + std::to_string(i));
    c.task_start = c.last_heard = now_s();
    set_.write(id, json({{"file", file}, {"output", output}, {"temp", c.temp}}).dump() + "\n");
  }

  void reap() {
    for (const ChildSet::Exit& e : set_.reap(on_record_)) {
      Baker& c = bakers_[static_cast<size_t>(e.id)];
      const std::string tail = unreadable_[e.id] + set_.tail(e.id);
      const std::string how = c.stop_reason.empty() ? "Blender stopped (" + describe_status(e.status) + ")"
                                                    : c.stop_reason;
      if (c.task >= 0) {
        for (const auto& p : bake::temp_leftovers(c.temp)) remove_quietly(p);
        const std::string& file = o_.files[static_cast<size_t>(c.task)];
        const int i = c.task;
        c.task = -1;
        finish(i, bake::failed_file(file, file + ": " + how + " while baking it; Blender's last output: " +
                                              last_lines(tail), now_s() - c.task_start));
        if (!pending_.empty() && startup_error_.empty()) spawn_later_ = true;
      } else if (!c.ready) {
        startup_error_ = "Blender " + blender_ + " could not start the Coverbal driver (from " + driver_.where +
                         "): " + how + "; its last output: " + last_lines(tail);
      }
    }
    if (spawn_later_) {
      spawn_later_ = false;
      // (not after an interrupt: a SIGTERM from a farm manager may have reached the Blenders as well)
      if (!pending_.empty() && set_.running_count() < static_cast<size_t>(o_.jobs) && !ProgressDisplay::interrupted())
        spawn();
    }
  }

  void stop_all() {
    set_.stop_all(kStopGraceS, on_record_);
    for (const Baker& c : bakers_)
      if (c.task >= 0)
        for (const auto& p : bake::temp_leftovers(c.temp)) remove_quietly(p);
  }

  const bake::Options& o_;
  std::string blender_;
  Driver driver_;
  ProgressDisplay& display_;
  Io& io_;
  Progress sink_ = display_.sink();
  std::vector<json> results_;
  std::deque<int> pending_;
  ChildSet set_{ChildSet::Options{kTailBytes, kRecordFd}};
  std::vector<Baker> bakers_;                  // by ChildSet id
  std::map<int, std::string> unreadable_;      // records that were not JSON, for messages
  ChildSet::RecordFn on_record_ = [this](int id, const std::string& line) { on_record(id, line); };
  size_t done_ = 0;
  std::string startup_error_;
  bool spawn_later_ = false;
  std::optional<std::string> blender_version_;
};

#endif  // !_WIN32

int run(const Args& args, Io& io) {
  const bake::Options o = bake::parse_options(args);
#if defined(_WIN32)
  (void)o;
  io.err << "coverbal bake: not available on Windows in this version (its Blender process pool is POSIX only); "
            "bake in Blender with Coverbal's Bake All, or run coverbal bake on Linux or macOS\n";
  return kFailure;
#else
  const Driver driver = locate_driver();
  const double t0 = now_s();
  bake::RunInfo info;
  info.started = bake::iso_utc(static_cast<long long>(std::time(nullptr)));
  if (!o.in_place) fs::create_directories(o.output_dir);

  ProgressDisplay display(o.progress, io);
  std::string error;
  const std::string blender = find_executable(o.blender, error);
  info.blender_path = blender.empty() ? o.blender : blender;
  json files = json::array();
  struct sigaction ignore{}, previous{};
  ignore.sa_handler = SIG_IGN;
  ::sigaction(SIGPIPE, &ignore, &previous);
  if (blender.empty()) {
    for (const std::string& f : o.files) {
      files.push_back(bake::failed_file(f, f + ": " + error));
      display.json(files.back());
      if (display.mode() != ProgressMode::kJson) display.log("failed " + f + ": " + error);
    }
  } else {
    Pool pool(o, blender, driver, display, io);
    const bool finished = pool.run() && !ProgressDisplay::interrupted();  // (a signal after the last file too)
    ::sigaction(SIGPIPE, &previous, nullptr);
    if (!finished) {
      display.finish();
      size_t saved = 0;
      for (const auto& r : pool.results())
        if (!r.is_null() && r.value("status", "") == "ok") ++saved;
      io.err << "coverbal bake: interrupted: every Blender was stopped and its unfinished save removed; " << saved
             << " file" << (saved == 1 ? " was" : "s were") << " baked and saved whole before that; no report written\n";
      return kCancelled;
    }
    for (const auto& r : pool.results()) files.push_back(r);
    info.blender_version = pool.blender_version();
  }
  ::sigaction(SIGPIPE, &previous, nullptr);
  info.seconds = now_s() - t0;
  const json report = bake::report(o, info, files);
  if (!o.report.empty()) write_file_atomically(o.report, report.dump(1) + "\n");
  const json& s = report["summary"];
  json end = s;
  end["type"] = "summary";
  end["report"] = o.report.empty() ? json() : json(o.report);
  display.json(end);
  display.finish();
  io.out << "coverbal bake: baked " << s["ok"].get<long>() << ", skipped " << s["skipped"].get<long>() << ", failed "
         << s["failed"].get<long>() << " of " << s["files"].get<long>() << " files";
  if (!o.report.empty()) io.out << "; report " << o.report;
  io.out << "\n";
  return s["failed"].get<long>() > 0 ? kFailure : kOk;
#endif
}

const CommandRegistration reg({
    "bake",
    "bake every speech link of .blend files in headless Blenders (batch, farms)",
    "SCENE.blend [SCENE.blend ...] (--output-dir DIR | --in-place)\n"
    "                     [--link ARMATURE[:STRIP] ...] [--model MODEL] [--seed N] [--jobs N]\n"
    "                     [--report REPORT.json] [--blender PATH] [--progress auto|text|json|none] [--force]",
    "Opens each file in a headless Blender with the Coverbal add-on (from COVERBAL_ADDON_DIR, this build's\n"
    "source tree, or the Coverbal installed in that Blender), bakes every speech link of every scene (or the\n"
    "--link ones) as Bake All does, and saves it to DIR/<same name>.blend or over itself (atomically, the\n"
    "previous version kept as .blend1). Files already baked from the same audio, model and settings are\n"
    "skipped unless --force. Exit status: 0 all baked, 1 some failed (see the report), 2 usage, 130 interrupted.\n"
    "Report format and the plain Blender form for farm scripts: docs/batch.md.",
    {
        {"output-dir", 0, true, false, "save the baked files here (created if missing)", "DIR"},
        {"in-place", 0, false, false, "save over each file (its previous version becomes <name>.blend1)", ""},
        {"link", 0, true, true, "bake only this armature's links (and only the one to STRIP)", "ARMATURE[:STRIP]"},
        {"model", 0, true, false, "model file for every link (default: each link's own; empty: the demo model)",
         "MODEL"},
        {"seed", 0, true, false, "variation seed for every link (default: each link's own)", "N"},
        {"jobs", 'j', true, false, "Blender processes at once (default 1)", "N"},
        {"report", 0, true, false, "write the JSON report (docs/batch.md) here", "REPORT.json"},
        {"blender", 0, true, false, "Blender executable (default: blender on PATH)", "PATH"},
        {"force", 0, false, false, "bake files that are already up to date too", ""},
        {"timeout", 0, true, false, "stop a Blender that reports nothing for this long (default 600)", "SECONDS"},
        progress_option(),
    },
    &run,
});

}  // namespace
}  // namespace coverbal::cli
