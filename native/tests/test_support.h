// SPDX-License-Identifier: GPL-3.0-or-later
// Helpers shared by the unit tests: where the real data lives, and skipping when it is absent.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace coverbal::testing {

// ../shared/data beside the checkout (or $COVERBAL_SHARED_DATA).
inline std::string shared_data_dir() {
  if (const char* env = std::getenv("COVERBAL_SHARED_DATA")) return env;
  return COVERBAL_SHARED_DATA_DIR;
}

// The checkout (or $COVERBAL_SOURCE_DIR: a test program run away from the tree it was built in, e.g. on the
// Windows and macOS runners of .github/workflows/platforms.yml).
inline std::string source_dir() {
  if (const char* env = std::getenv("COVERBAL_SOURCE_DIR")) return env;
  return COVERBAL_SOURCE_DIR;
}

// Path of a file under shared data, or "" if it is absent.
inline std::string shared_file(const std::string& relative) {
  const std::filesystem::path p = std::filesystem::path(shared_data_dir()) / relative;
  return std::filesystem::exists(p) ? p.string() : std::string();
}

}  // namespace coverbal::testing

// Skips the current test, saying which file is missing, when shared data is absent.
#define COVERBAL_REQUIRE_SHARED(var, relative)                                                \
  const std::string var = ::coverbal::testing::shared_file(relative);                         \
  if (var.empty()) GTEST_SKIP() << "shared data file absent: " << ::coverbal::testing::shared_data_dir() \
                                << "/" << (relative) << " (tests on real data skipped)"
