// SPDX-License-Identifier: GPL-3.0-or-later
// The `coverbal` tool as a library: a registry of sub-commands and the dispatcher main() calls. Each
// cmd_<name>.cpp describes its command once (usage, help, options) and registers it with a static
// CommandRegistration (the library is linked as objects, so every registration is kept), so a new command is one
// file; the dispatcher parses the options, prints --help, and maps errors to exit codes.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include "cli/args.h"

namespace coverbal::cli {

// Exit codes shared by every command.
enum ExitCode : int { kOk = 0, kFailure = 1, kUsage = 2, kCancelled = 130 };

// Where a command writes: results on `out`, progress, logs and errors on `err`.
struct Io {
  std::ostream& out;
  std::ostream& err;
  bool err_is_terminal = false;  // progress "auto" draws a bar only on a terminal
};

struct Command {
  std::string name;
  std::string summary;      // one line for `coverbal --help`
  std::string usage;        // after "coverbal NAME ", e.g. "SPEECH [-o features.csv]"
  std::string description;  // the paragraphs of --help above the options
  std::vector<OptionSpec> options;
  // Runs with parsed options. Throwing InputError / std::invalid_argument prints "coverbal NAME: error: ..." and
  // exits kFailure; UsageError exits kUsage; Cancelled exits kCancelled.
  int (*run)(const Args& args, Io& io);
};

std::vector<Command>& commands();  // sorted by name when listed

struct CommandRegistration {
  explicit CommandRegistration(Command c) { commands().push_back(std::move(c)); }
};

// --progress MODE, the same on every long command (cli/progress_display.h).
OptionSpec progress_option();

// The whole tool: argv without the program name. Never throws.
int run_command_line(const std::vector<std::string>& argv, Io& io);
// --help text of one command.
std::string command_help(const Command& command);

}  // namespace coverbal::cli
