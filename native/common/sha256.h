// SPDX-License-Identifier: GPL-3.0-or-later
// SHA-256 (FIPS 180-4), incremental: update() any number of times, then hex() once. Used for the model
// container's integrity hash and the training manifest's file hashes; a small own implementation so that no
// platform needs a crypto library (docs/platforms.md). Checked against the FIPS 180-4 / NIST CAVP test vectors
// in native/tests/test_common_sha256.cpp.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace coverbal {

class Sha256 {
 public:
  Sha256();
  void update(const void* data, std::size_t n);
  void update(std::string_view s) { update(s.data(), s.size()); }
  // The 32-byte digest; finishes the hash (further update() calls throw std::logic_error).
  std::array<std::uint8_t, 32> digest();
  // digest() as 64 lower-case hex digits.
  std::string hex();

 private:
  void block(const std::uint8_t* p);  // compresses one 64-byte block into state_
  std::array<std::uint32_t, 8> state_;
  std::array<std::uint8_t, 64> buffer_{};
  std::size_t buffered_ = 0;
  std::uint64_t length_ = 0;  // bytes hashed so far
  bool finished_ = false;
};

}  // namespace coverbal
