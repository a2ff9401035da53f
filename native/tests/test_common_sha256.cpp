// SPDX-License-Identifier: GPL-3.0-or-later
// SHA-256 against the FIPS 180-4 examples and NIST CAVP short/long messages, and incremental == one-shot for
// every split of a message that crosses the 55/56/64-byte padding boundaries.
#include <gtest/gtest.h>

#include <string>

#include "common/sha256.h"

namespace {

std::string sha(const std::string& s) {
  coverbal::Sha256 h;
  h.update(s);
  return h.hex();
}

TEST(Sha256, FipsExamples) {
  EXPECT_EQ(sha(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),  // 448 bits: padding spills a block
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha("abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmnoijklmnopjklmnopqklmnopqrlmnopqrsmnopqrst"
                "nopqrstu"),
            "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
}

TEST(Sha256, MillionAs) {
  coverbal::Sha256 h;
  const std::string chunk(1000, 'a');
  for (int i = 0; i < 1000; ++i) h.update(chunk);
  EXPECT_EQ(h.hex(), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, NistShortMessages) {  // SHA256ShortMsg.rsp: Len = 8 and Len = 16
  EXPECT_EQ(sha(std::string(1, '\xd3')), "28969cdfa74a12c82f3bad960b0b000aca2ac329deea5c2328ebc6f2ba9802c1");
  EXPECT_EQ(sha("\x11\xaf"), "5ca7133fa735326081558ac312c620eeca9970d1e70a4b95533d956f072d1f98");
}

TEST(Sha256, IncrementalEqualsOneShot) {
  std::string msg;
  for (int i = 0; i < 200; ++i) msg += static_cast<char>((i * 37 + 11) & 0xff);
  for (size_t len : {0u, 1u, 55u, 56u, 57u, 63u, 64u, 65u, 119u, 120u, 128u, 200u}) {
    const std::string m = msg.substr(0, len);
    const std::string whole = sha(m);
    for (size_t cut = 0; cut <= len; ++cut) {
      coverbal::Sha256 h;
      h.update(m.data(), cut);
      h.update(m.data() + cut, len - cut);
      ASSERT_EQ(h.hex(), whole) << "length " << len << " split at " << cut;
    }
  }
}

TEST(Sha256, UpdateAfterDigestIsMisuse) {
  coverbal::Sha256 h;
  h.update("x");
  h.hex();
  EXPECT_THROW(h.update("y"), std::logic_error);
  EXPECT_THROW(h.digest(), std::logic_error);
}

}  // namespace
