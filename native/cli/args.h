// SPDX-License-Identifier: GPL-3.0-or-later
// A small, strict option parser for the sub-commands: --name value, --name=value, -o value, flags,
// positionals. Unknown options are usage errors (they are usually typos in farm scripts).
#pragma once

#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace coverbal::cli {

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct OptionSpec {
  std::string name;       // long name without dashes, e.g. "fps"
  char short_name = 0;    // e.g. 'o'
  bool takes_value = true;
  bool repeatable = false;
  std::string help;
  std::string value_name = "VALUE";
};

class Args {
 public:
  // Parses; throws UsageError. "--help"/"-h" sets help().
  Args(const std::vector<std::string>& argv, const std::vector<OptionSpec>& specs);

  bool help() const { return help_; }
  bool has(const std::string& name) const { return values_.count(name) > 0; }
  std::string get(const std::string& name, const std::string& fallback = "") const;
  const std::vector<std::string>& all(const std::string& name) const;
  double get_double(const std::string& name, double fallback) const;
  long long get_int(const std::string& name, long long fallback) const;
  const std::vector<std::string>& positionals() const { return positionals_; }

  // Formats the option list for --help.
  static std::string describe(const std::vector<OptionSpec>& specs);

 private:
  std::map<std::string, std::vector<std::string>> values_;
  std::vector<std::string> positionals_;
  bool help_ = false;
};

}  // namespace coverbal::cli
