// SPDX-License-Identifier: GPL-3.0-or-later
// Plots are drawn by matplotlib in a child Python (COVERBAL_PYTHON, default `python3` on PATH): the CLI writes
// the data, a script of scripts/plots/ draws it. The scripts are embedded when the tool is built
// (cli/embedded_plots.h, generated), so the installed tool needs no source tree and the plots have one source.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace coverbal::cli {

// Writes `files` (name, contents) and `script` into a fresh temporary folder, runs
//   python script.py <folder>/<file 1> ... <extra args...>
// and removes the folder. Throws InputError naming `output` if Python cannot run or the script fails.
void run_plot(const char* script, const std::vector<std::pair<std::string, std::string>>& files,
              const std::vector<std::string>& extra_args, const std::string& output);

}  // namespace coverbal::cli
