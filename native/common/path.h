// SPDX-License-Identifier: GPL-3.0-or-later
// File names cross the project as UTF-8 std::string (Python's str, Blender's paths, JSON). To open one, make a
// std::filesystem::path with path_from_utf8: on Windows that is the UTF-16 name the system calls need (a narrow
// char* there means the ANSI code page, which cannot spell most artists' user folders); elsewhere it is the
// same bytes. path_to_utf8 is the way back.
#pragma once

#include <filesystem>
#include <cstdlib>
#include <string>

namespace coverbal {

inline std::filesystem::path path_from_utf8(const std::string& utf8) {
#if defined(_WIN32)
  return std::filesystem::u8path(utf8);
#else
  return std::filesystem::path(utf8);
#endif
}

inline std::string path_to_utf8(const std::filesystem::path& p) {
#if defined(_WIN32)
  const auto u8 = p.u8string();
  return std::string(u8.begin(), u8.end());
#else
  return p.string();
#endif
}

// The environment variable `name` as UTF-8 (on Windows read as UTF-16: getenv gives the ANSI code page), or
// empty when it is unset.
inline std::string env_utf8(const char* name) {
#if defined(_WIN32)
  std::wstring wname(name, name + std::char_traits<char>::length(name));
  const wchar_t* value = ::_wgetenv(wname.c_str());
  return value ? path_to_utf8(std::filesystem::path(value)) : std::string();
#else
  const char* value = std::getenv(name);
  return value ? std::string(value) : std::string();
#endif
}

}  // namespace coverbal
