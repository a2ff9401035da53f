// SPDX-License-Identifier: GPL-3.0-or-later
#include "cli/plot.h"

#if defined(_WIN32)
#include <process.h>
#else
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>
extern char** environ;
#endif

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "common/error.h"
#include "common/path.h"

namespace coverbal::cli {

std::string plot_python() {
  const std::string env_python = env_utf8("COVERBAL_PYTHON");
  if (!env_python.empty()) return env_python;
#ifdef COVERBAL_PLOT_PYTHON
#if defined(_WIN32)
  if (std::filesystem::exists(COVERBAL_PLOT_PYTHON)) return COVERBAL_PLOT_PYTHON;
#else
  if (::access(COVERBAL_PLOT_PYTHON, X_OK) == 0) return COVERBAL_PLOT_PYTHON;
#endif
#endif
#if defined(_WIN32)
  return "python";  // the python.org installer's name on PATH (where the Store's App Execution Alias may answer)
#else
  return "python3";
#endif
}

namespace {
// A new private folder in the temporary folder: mkdtemp (mode 0700) on POSIX; on Windows a fresh random name
// in the user's own temporary folder (%TEMP% is private to the user there).
std::filesystem::path make_temp_folder(const std::string& for_file) {
  namespace fs = std::filesystem;
#if !defined(_WIN32)
  std::string pattern = (fs::temp_directory_path() / "coverbal_plot_XXXXXX").string();
  if (!::mkdtemp(pattern.data())) throw InputError(for_file, "cannot create a temporary folder for the plot");
  return pattern;
#else
  std::random_device rd;
  for (int attempt = 0; attempt < 100; ++attempt) {
    const fs::path dir = fs::temp_directory_path() / ("coverbal_plot_" + std::to_string(rd()));
    std::error_code ec;
    if (fs::create_directory(dir, ec)) return dir;
  }
  throw InputError(for_file, "cannot create a temporary folder for the plot");
#endif
}

// Runs argv[0] (searched on PATH) with the arguments and waits: its exit status, or -1 if it could not start.
int run_and_wait(const std::vector<std::string>& argv_s) {
#if defined(_WIN32)
  // _wspawnvp joins the arguments with spaces: each one is quoted by the rules CommandLineToArgvW reads back.
  std::vector<std::wstring> quoted;
  for (const std::string& a : argv_s) {
    const std::wstring w = path_from_utf8(a).wstring();
    std::wstring q = L"\"";
    size_t slashes = 0;
    for (wchar_t c : w) {
      if (c == L'\\') {
        ++slashes;
        continue;
      }
      q.append(c == L'"' ? 2 * slashes + 1 : slashes, L'\\');
      slashes = 0;
      q.push_back(c);
    }
    q.append(2 * slashes, L'\\');
    q.push_back(L'"');
    quoted.push_back(std::move(q));
  }
  std::vector<const wchar_t*> wargv;
  for (const auto& q : quoted) wargv.push_back(q.c_str());
  wargv.push_back(nullptr);
  const intptr_t status = ::_wspawnvp(_P_WAIT, path_from_utf8(argv_s[0]).wstring().c_str(), wargv.data());
  return status < 0 ? -1 : static_cast<int>(status);
#else
  std::vector<std::string> copy = argv_s;
  std::vector<char*> argv;
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawnp(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
#endif
}
}  // namespace

void run_plot(const char* script, const std::vector<std::pair<std::string, std::string>>& files,
              const std::vector<std::string>& extra_args, const std::string& output) {
  namespace fs = std::filesystem;
  const fs::path dir = make_temp_folder(output);
  const std::string script_path = path_to_utf8(dir / "plot.py");
  // The script is preceded by an import check, so that a Python without numpy or matplotlib is named as such
  // (exit 3) instead of failing somewhere in the plot.
  std::ofstream(path_from_utf8(script_path)) << "import sys\n"
                                "try:\n"
                                "    import numpy, matplotlib\n"
                                "except ImportError as e:\n"
                                "    sys.stderr.write('%s: %s\\n' % (sys.executable, e))\n"
                                "    sys.exit(3)\n"
                             << script;
  const std::string python = plot_python();
  std::vector<std::string> argv_s = {python, script_path};
  for (const auto& [name, contents] : files) {
    const std::string p = path_to_utf8(dir / name);
    std::ofstream(path_from_utf8(p)) << contents;
    argv_s.push_back(p);
  }
  argv_s.insert(argv_s.end(), extra_args.begin(), extra_args.end());
  const int status = run_and_wait(argv_s);
  std::error_code ec;
  fs::remove_all(dir, ec);
  if (status < 0) throw InputError(output, "cannot run " + python + " for the plot (set COVERBAL_PYTHON)");
  if (status == 3)
    throw InputError(output, "cannot plot: " + python + " has no numpy or matplotlib (install them there, or set "
                             "COVERBAL_PYTHON to a Python that has them)");
  if (status != 0)
    throw InputError(output, "plotting failed (" + python + " with numpy and matplotlib; see the messages above)");
}

}  // namespace coverbal::cli
