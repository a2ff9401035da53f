// SPDX-License-Identifier: GPL-3.0-or-later
#include "cli/plot.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "common/error.h"

extern char** environ;

namespace coverbal::cli {

std::string plot_python() {
  const char* env_python = std::getenv("COVERBAL_PYTHON");
  if (env_python && *env_python) return env_python;
#ifdef COVERBAL_PLOT_PYTHON
  if (::access(COVERBAL_PLOT_PYTHON, X_OK) == 0) return COVERBAL_PLOT_PYTHON;
#endif
  return "python3";
}

void run_plot(const char* script, const std::vector<std::pair<std::string, std::string>>& files,
              const std::vector<std::string>& extra_args, const std::string& output) {
  namespace fs = std::filesystem;
  std::string pattern = (fs::temp_directory_path() / "coverbal_plot_XXXXXX").string();
  if (!::mkdtemp(pattern.data())) throw InputError(output, "cannot create a temporary folder for the plot");
  const fs::path dir = pattern;
  const std::string script_path = (dir / "plot.py").string();
  // The script is preceded by an import check, so that a Python without numpy or matplotlib is named as such
  // (exit 3) instead of failing somewhere in the plot.
  std::ofstream(script_path) << "import sys\n"
                                "try:\n"
                                "    import numpy, matplotlib\n"
                                "except ImportError as e:\n"
                                "    sys.stderr.write('%s: %s\\n' % (sys.executable, e))\n"
                                "    sys.exit(3)\n"
                             << script;
  const std::string python = plot_python();
  std::vector<std::string> argv_s = {python, script_path};
  for (const auto& [name, contents] : files) {
    const std::string p = (dir / name).string();
    std::ofstream(p) << contents;
    argv_s.push_back(p);
  }
  argv_s.insert(argv_s.end(), extra_args.begin(), extra_args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int spawn = posix_spawnp(&pid, python.c_str(), nullptr, nullptr, argv.data(), environ);
  int status = 0;
  if (spawn == 0) waitpid(pid, &status, 0);
  std::error_code ec;
  fs::remove_all(dir, ec);
  if (spawn != 0) throw InputError(output, "cannot run " + python + " for the plot (set COVERBAL_PYTHON)");
  if (WIFEXITED(status) && WEXITSTATUS(status) == 3)
    throw InputError(output, "cannot plot: " + python + " has no numpy or matplotlib (install them there, or set "
                             "COVERBAL_PYTHON to a Python that has them)");
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw InputError(output, "plotting failed (" + python + " with numpy and matplotlib; see the messages above)");
}

}  // namespace coverbal::cli
