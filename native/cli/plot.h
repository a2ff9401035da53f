// SPDX-License-Identifier: GPL-3.0-or-later
// Plots are drawn by matplotlib in a child Python (plot_python()): the CLI writes
// the data, a script of scripts/plots/ draws it. The scripts are embedded when the tool is built
// (cli/embedded_plots.h, generated), so the installed tool needs no source tree and the plots have one source.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace coverbal::cli {

// The Python that draws: $COVERBAL_PYTHON if set, else the one the build found with numpy and matplotlib
// (COVERBAL_PLOT_PYTHON, native/CMakeLists.txt) if it is still there, else `python3` on PATH.
std::string plot_python();

// Writes `files` (name, contents) and `script` into a fresh temporary folder, runs
//   python script.py <folder>/<file 1> ... <extra args...>
// and removes the folder. Throws InputError naming `output` if Python cannot run, lacks numpy or matplotlib (the
// message names that Python) or the script fails.
void run_plot(const char* script, const std::vector<std::pair<std::string, std::string>>& files,
              const std::vector<std::string>& extra_args, const std::string& output);

}  // namespace coverbal::cli
