// SPDX-License-Identifier: GPL-3.0-or-later
#include <algorithm>
#include <exception>
#include <ostream>

#include "cli/command.h"
#include "common/progress.h"

namespace coverbal::cli {

std::vector<Command>& commands() {
  static std::vector<Command> all;
  return all;
}

OptionSpec progress_option() {
  return {"progress", 0, true, false, "auto (a bar on a terminal), text, json (JSON lines on standard error), none",
          "MODE"};
}

std::string command_help(const Command& c) {
  std::string text = "usage: coverbal " + c.name + (c.usage.empty() ? "" : " " + c.usage) + "\n\n";
  if (!c.description.empty()) text += c.description + "\n\n";
  return text + "options:\n" + Args::describe(c.options);
}

namespace {

void print_overview(std::ostream& out) {
  std::vector<const Command*> sorted;
  for (const auto& c : commands()) sorted.push_back(&c);
  std::sort(sorted.begin(), sorted.end(), [](const Command* a, const Command* b) { return a->name < b->name; });
  out << "coverbal " << COVERBAL_VERSION
      << ": speech-driven coverbal gesture animation (Chiu & Marsella 2014)\n\n"
         "usage: coverbal COMMAND [options]   (coverbal COMMAND --help for details)\n\ncommands:\n";
  for (const Command* c : sorted) {
    std::string n = "  " + c->name;
    n.resize(std::max<size_t>(n.size() + 2, 16), ' ');
    out << n << c->summary << "\n";
  }
}

}  // namespace

int run_command_line(const std::vector<std::string>& argv, Io& io) {
  if (argv.empty() || argv[0] == "--help" || argv[0] == "-h" || argv[0] == "help") {
    print_overview(argv.empty() ? io.err : io.out);
    return argv.empty() ? kUsage : kOk;
  }
  if (argv[0] == "--version") {
    io.out << "coverbal " << COVERBAL_VERSION << "\n";
    return kOk;
  }
  const std::string& name = argv[0];
  const auto it = std::find_if(commands().begin(), commands().end(), [&](const Command& c) { return c.name == name; });
  if (it == commands().end()) {
    io.err << "coverbal: unknown command '" << name << "' (see coverbal --help)\n";
    return kUsage;
  }
  const Command& command = *it;
  try {
    const Args args(std::vector<std::string>(argv.begin() + 1, argv.end()), command.options);
    if (args.help()) {
      io.out << command_help(command);
      return kOk;
    }
    return command.run(args, io);
  } catch (const UsageError& e) {
    io.err << "coverbal " << name << ": " << e.what() << "\n(see coverbal " << name << " --help)\n";
    return kUsage;
  } catch (const Cancelled&) {
    io.err << "coverbal " << name << ": cancelled; nothing was written\n";
    return kCancelled;
  } catch (const std::exception& e) {
    io.err << "coverbal " << name << ": error: " << e.what() << "\n";
    return kFailure;
  }
}

}  // namespace coverbal::cli
