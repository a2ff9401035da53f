// SPDX-License-Identifier: GPL-3.0-or-later
// coverbal: the command-line face of the pipeline, for pipeline TDs and render farms (cli/command.h).
#if defined(_WIN32)
#include <windows.h>
#include <io.h>
#include <shellapi.h>
#else
#include <unistd.h>
#endif

#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "cli/command.h"

namespace {
// The arguments as UTF-8 (file names included; common/path.h). On Windows argv is in the ANSI code page, so
// they are read again from the UTF-16 command line.
std::vector<std::string> utf8_arguments(int argc, char** argv) {
#if defined(_WIN32)
  int n = 0;
  wchar_t** wide = ::CommandLineToArgvW(::GetCommandLineW(), &n);
  if (!wide) return std::vector<std::string>(argv + 1, argv + argc);  // the narrow ones, rather than none
  std::vector<std::string> out;
  for (int i = 1; wide && i < n; ++i) {
    const int bytes = ::WideCharToMultiByte(CP_UTF8, 0, wide[i], -1, nullptr, 0, nullptr, nullptr);
    std::string s(static_cast<size_t>(bytes > 0 ? bytes - 1 : 0), '\0');
    if (bytes > 1) ::WideCharToMultiByte(CP_UTF8, 0, wide[i], -1, s.data(), bytes, nullptr, nullptr);
    out.push_back(std::move(s));
  }
  ::LocalFree(wide);
  return out;
#else
  return std::vector<std::string>(argv + 1, argv + argc);
#endif
}

bool stderr_is_terminal() {
#if defined(_WIN32)
  return ::_isatty(::_fileno(stderr)) != 0;
#else
  return ::isatty(STDERR_FILENO) != 0;
#endif
}
}  // namespace

int main(int argc, char** argv) {
#if defined(_WIN32)
  // UTF-8 messages on the console while we run; the user's code page is given back afterwards.
  const UINT previous_cp = ::GetConsoleOutputCP();
  ::SetConsoleOutputCP(CP_UTF8);
#endif
  coverbal::cli::Io io{std::cout, std::cerr, stderr_is_terminal()};
  const int code = coverbal::cli::run_command_line(utf8_arguments(argc, argv), io);
  std::cout.flush();
  std::cerr.flush();
#if defined(_WIN32)
  if (previous_cp != 0) ::SetConsoleOutputCP(previous_cp);
#endif
  return code;
}
