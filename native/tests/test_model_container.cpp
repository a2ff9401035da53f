// SPDX-License-Identifier: GPL-3.0-or-later
// The safetensors-layout model container: round trip, numpy-compatible layout, damage detection.
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "model/container.h"

using namespace coverbal;
using namespace coverbal::model;

namespace {
Container sample() {
  Container c;
  c.metadata["coverbal.format"] = "coverbal-model";
  c.metadata["note"] = "unicode \xc3\xa9 and \"quotes\"";
  Eigen::MatrixXd m(2, 3);
  m << 1, 2, 3, 4, 5, 6.5;
  c.put("weights", m);
  c.put("labels", std::vector<int>{0, 1, 1, -4});
  c.put("empty", Eigen::MatrixXd(0, 4));
  return c;
}
}  // namespace

TEST(Container, RoundTrip) {
  const std::string bytes = sample().to_bytes();
  const Container back = Container::from_bytes(bytes, "m.cvb");
  EXPECT_EQ(back.meta("note"), "unicode \xc3\xa9 and \"quotes\"");
  Eigen::MatrixXd m = back.matrix("weights");
  ASSERT_EQ(m.rows(), 2);
  ASSERT_EQ(m.cols(), 3);
  EXPECT_DOUBLE_EQ(m(1, 2), 6.5);
  EXPECT_DOUBLE_EQ(m(0, 1), 2.0);
  EXPECT_EQ(back.ints("labels"), (std::vector<int>{0, 1, 1, -4}));
  EXPECT_EQ(back.matrix("empty").rows(), 0);
  EXPECT_EQ(back.to_bytes(), bytes);  // deterministic
}

TEST(Container, SafetensorsLayoutRowMajor) {
  const std::string bytes = sample().to_bytes();
  std::uint64_t n = 0;
  std::memcpy(&n, bytes.data(), 8);
  EXPECT_EQ((8 + n) % 8, 0u);
  const std::string header = bytes.substr(8, n);
  EXPECT_NE(header.find("\"dtype\":\"F64\""), std::string::npos);
  EXPECT_NE(header.find("\"shape\":[2,3]"), std::string::npos);
  // The data section starts with "empty" (0 bytes), then "labels" (16 bytes), then weights row-major.
  const std::string data = bytes.substr(8 + n);
  double second;
  std::memcpy(&second, data.data() + 16 + 8, 8);
  EXPECT_DOUBLE_EQ(second, 2.0);  // row-major: (0,1) follows (0,0)
}

TEST(Container, DamageIsDetectedWithClearMessages) {
  const std::string good = sample().to_bytes();
  auto expect_error = [](const std::string& bytes, const char* fragment) {
    try {
      Container::from_bytes(bytes, "bad.cvb");
      ADD_FAILURE() << "no error, expected: " << fragment;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
      EXPECT_EQ(std::string(e.what()).rfind("bad.cvb: ", 0), 0u) << e.what();
    }
  };
  expect_error("", "too short");
  expect_error(std::string("RIFF\x24\x00\x00\x00WAVEfmt ", 16), "not a model file (it is a RIFF file: WAV audio?)");
  expect_error("HIERARCHY\nROOT Hips\n{\n", "not a model file (it is a BVH motion file)");
  expect_error("some text that is long enough", "not a model file (it does not start with a Coverbal model header)");
  std::string long_header = good.substr(0, 20);  // the length says more than the file holds
  expect_error(long_header, "model file is truncated: its header says");
  expect_error(good.substr(0, good.size() - 5), "truncated");
  std::string flipped = good;
  flipped[flipped.size() - 3] ^= 0x10;
  expect_error(flipped, "corrupted");
  std::string bad_json = good;
  bad_json[9] = '#';
  expect_error(bad_json, "not JSON");
  expect_error(good + "xx", "trailing bytes");
  // Any truncation point fails cleanly.
  for (std::size_t cut = 0; cut < good.size(); cut += 13) {
    try {
      Container::from_bytes(good.substr(0, cut), "cut.cvb");
      ADD_FAILURE() << "truncated at " << cut << " loaded";
    } catch (const InputError&) {
    }
  }
}

namespace {
// A safetensors file whose one array has the given shape text and no data bytes.
std::string file_with_shape(const std::string& shape, const std::string& offsets = "[0,0]") {
  std::string header = "{\"a\":{\"dtype\":\"F64\",\"shape\":" + shape + ",\"data_offsets\":" + offsets + "}}";
  while ((8 + header.size()) % 8) header += ' ';
  std::string out(8, '\0');
  for (int i = 0; i < 8; ++i) out[static_cast<std::size_t>(i)] = static_cast<char>((header.size() >> (8 * i)) & 0xff);
  return out + header;
}
}  // namespace

TEST(Container, AShapeLargerThanTheFileIsRefusedBeforeItsCountWrapsAround) {
  // [2^40, 2^40] elements are 2^80: in 64 bits that product is 0, which used to match the empty data, and reading
  // the array then asked for 2^80 doubles. The count is checked against the data before each product.
  try {
    Container::from_bytes(file_with_shape("[1099511627776,1099511627776]"), "big.cvb");
    ADD_FAILURE() << "loaded a [2^40, 2^40] array from an empty data section";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("big.cvb: array 'a' has a shape larger than the file"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(Container::from_bytes(file_with_shape("[4294967296,4294967296,16]"), "big.cvb"), InputError);
  // An array with a zero dimension holds no data, however large the others are.
  const Container c = Container::from_bytes(file_with_shape("[1099511627776,0]"), "empty.cvb");
  EXPECT_EQ(c.matrix("a").rows(), 1099511627776LL);
  EXPECT_EQ(c.matrix("a").cols(), 0);
}

TEST(Container, NumbersThatDoNotFitTheirIntegerTypeAreRefusedNamingTheArrayAndKey) {
  // A float where an offset or a dimension is read used to be cast to a 64-bit integer: undefined behaviour
  // beyond its range (the model fuzzer's 8.5e61).
  for (const auto& [shape, offsets] : std::vector<std::pair<std::string, std::string>>{
           {"[1]", "[0,8.5e61]"}, {"[1]", "[-1,0]"}, {"[1]", "[0,18446744073709551616]"}, {"[1e30]", "[0,0]"},
           {"[9223372036854775808]", "[0,0]"}, {"[0.5]", "[0,0]"}}) {
    try {
      Container::from_bytes(file_with_shape(shape, offsets), "odd.cvb");
      ADD_FAILURE() << "loaded shape " << shape << " offsets " << offsets;
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("odd.cvb: array 'a' has a malformed header entry"), std::string::npos) << what;
      EXPECT_TRUE(what.find("'data_offsets'") != std::string::npos || what.find("'shape'") != std::string::npos)
          << what;
    }
  }
}

TEST(Container, MissingArraysAndWrongTypesNameTheArray) {
  const Container c = Container::from_bytes(sample().to_bytes(), "m.cvb");
  EXPECT_THROW(c.matrix("nope"), InputError);
  EXPECT_THROW(c.ints("weights"), InputError);
  EXPECT_THROW(c.matrix("labels"), InputError);
  EXPECT_THROW(c.meta("missing"), InputError);
}

TEST(Container, Sha256KnownVector) {
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

// Messages quote text from the user's file; binary or ill-formed UTF-8 in it is escaped, so the message
// stays readable and converts to a Python str (pybind11 gave an empty message for raw invalid UTF-8).
TEST(PrintableText, KeepsWellFormedUtf8AndEscapesEverythingElse) {
  EXPECT_EQ(printable_text("plain ascii"), "plain ascii");
  EXPECT_EQ(printable_text("caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80"), "caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80");
  EXPECT_EQ(printable_text(std::string("a\0b\n", 4)), "a\\x00b\\x0a");
  EXPECT_EQ(printable_text("\xff\xfe"), "\\xff\\xfe");
  EXPECT_EQ(printable_text("\xc3"), "\\xc3");                      // sequence cut at the end
  EXPECT_EQ(printable_text("\xc0\xaf"), "\\xc0\\xaf");             // overlong '/'
  EXPECT_EQ(printable_text("\xed\xa0\x80"), "\\xed\\xa0\\x80");    // UTF-16 surrogate
  EXPECT_EQ(printable_text("\xf4\x90\x80\x80"), "\\xf4\\x90\\x80\\x80");  // beyond U+10FFFF
  EXPECT_EQ(printable_text("\xe2\x82x"), "\\xe2\\x82x");           // continuation missing
}

TEST(Container, BinaryInAHeaderKeyIsEscapedInTheMessage) {
  Container c;
  c.put(std::string("w\x01\x02", 3), Eigen::MatrixXd::Zero(1, 1));
  std::string bytes = c.to_bytes();
  // Give the array an unsupported dtype so the loader names it.
  const auto at = bytes.find("\"F64\"");
  ASSERT_NE(at, std::string::npos);
  bytes.replace(at, 5, "\"Q64\"");
  try {
    Container::from_bytes(bytes, "bin.cvb");
    ADD_FAILURE() << "loaded";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("w\\x01\\x02"), std::string::npos) << what;
    for (const char ch : what) EXPECT_FALSE(static_cast<unsigned char>(ch) < 0x20) << what;
  }
}
