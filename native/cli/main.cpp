// SPDX-License-Identifier: GPL-3.0-or-later
// coverbal: the command-line face of the pipeline, for pipeline TDs and render farms (cli/command.h).
#include <unistd.h>

#include <iostream>

#include "cli/command.h"

int main(int argc, char** argv) {
  coverbal::cli::Io io{std::cout, std::cerr, ::isatty(STDERR_FILENO) != 0};
  const int code = coverbal::cli::run_command_line(std::vector<std::string>(argv + 1, argv + argc), io);
  std::cout.flush();
  return code;
}
