// SPDX-License-Identifier: GPL-3.0-or-later
// BVH reader/writer: handwritten edge cases, malformed input, round trips, the real ZEGGS takes.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "common/error.h"
#include "motion/bvh.h"
#include "test_support.h"

using namespace coverbal;
using namespace coverbal::motion;

namespace {

const char* kTwoJoint =
    "HIERARCHY\n"
    "ROOT Hips\n"
    "{\n"
    "  OFFSET 0 0 0\n"
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    "  JOINT Arm\n"
    "  {\n"
    "    OFFSET 0 10 0\n"
    "    CHANNELS 3 Zrotation Yrotation Xrotation\n"
    "    End Site\n"
    "    {\n"
    "      OFFSET 0 5 0\n"
    "    }\n"
    "  }\n"
    "}\n"
    "MOTION\n"
    "Frames: 2\n"
    "Frame Time: 0.0333333\n"
    "1 2 3 10 20 30 40 50 60\n"
    "-1.5e1 2E-3 0 0 0 0 0 0 0\n";

// Expects parse_bvh to throw InputError whose message contains every fragment.
void expect_error(const std::string& text, std::initializer_list<const char*> fragments) {
  try {
    parse_bvh(text, "bad.bvh");
    FAIL() << "no error for:\n" << text.substr(0, 200);
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind("bad.bvh", 0), 0u) << msg;
    for (const char* f : fragments) EXPECT_NE(msg.find(f), std::string::npos) << "'" << f << "' not in: " << msg;
  }
}

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size())) s.replace(p, from.size(), to);
  return s;
}

}  // namespace

TEST(Bvh, ParsesHierarchyChannelsAndMotion) {
  const Motion m = parse_bvh(kTwoJoint);
  ASSERT_EQ(m.skeleton.joints.size(), 3u);
  EXPECT_EQ(m.skeleton.joints[0].name, "Hips");
  EXPECT_EQ(m.skeleton.joints[1].name, "Arm");
  EXPECT_EQ(m.skeleton.joints[1].parent, 0);
  EXPECT_TRUE(m.skeleton.joints[2].end_site);
  EXPECT_EQ(m.skeleton.joints[2].parent, 1);
  EXPECT_DOUBLE_EQ(m.skeleton.joints[2].offset.y(), 5.0);
  EXPECT_EQ(m.skeleton.channel_count, 9);
  EXPECT_EQ(m.skeleton.joints[1].first_channel, 6);
  EXPECT_EQ((m.skeleton.joints[0].rotation_axes()), (std::vector<int>{2, 0, 1}));
  EXPECT_EQ(m.frames(), 2);
  EXPECT_NEAR(m.fps(), 30.0, 1e-4);
  EXPECT_DOUBLE_EQ(m.channels(1, 0), -15.0);  // scientific notation
  EXPECT_DOUBLE_EQ(m.channels(1, 1), 0.002);
  EXPECT_DOUBLE_EQ(m.channels(0, 8), 60.0);
}

TEST(Bvh, AcceptsCrlfTabsAndOddSpacing) {
  std::string text = replace_all(kTwoJoint, "\n", "\r\n");
  text = replace_all(text, "  ", "\t");
  text = replace_all(text, "1 2 3", "1\t 2  \t3");
  const Motion m = parse_bvh(text);
  EXPECT_EQ(m.frames(), 2);
  EXPECT_DOUBLE_EQ(m.channels(0, 2), 3.0);
}

TEST(Bvh, PositionChannelsOnNonRootJoint) {
  const std::string text = replace_all(kTwoJoint, "CHANNELS 3 Zrotation Yrotation Xrotation",
                                       "CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation");
  const std::string motion = replace_all(replace_all(text, "1 2 3 10 20 30 40 50 60", "1 2 3 10 20 30 0 9 0 40 50 60"),
                                         "-1.5e1 2E-3 0 0 0 0 0 0 0", "0 0 0 0 0 0 0 0 0 0 0 0");
  const Motion m = parse_bvh(motion);
  EXPECT_EQ(m.skeleton.channel_count, 12);
  EXPECT_TRUE(m.skeleton.joints[1].has_position());
  EXPECT_DOUBLE_EQ(m.channels(0, 7), 9.0);
}

TEST(Bvh, ZeroFramesIsAnEmptyMotion) {
  std::string text = std::string(kTwoJoint);
  text = text.substr(0, text.find("Frames: 2")) + "Frames: 0\nFrame Time: 0.01\n";
  const Motion m = parse_bvh(text);
  EXPECT_EQ(m.frames(), 0);
  EXPECT_EQ(m.channels.cols(), 9);
}

TEST(Bvh, MalformedInputNamesFileLineAndProblem) {
  expect_error("", {"empty file"});
  expect_error("hello world", {"expected 'HIERARCHY'"});
  expect_error(replace_all(kTwoJoint, "-1.5e1 2E-3 0 0 0 0 0 0 0\n", ""), {"truncated motion", "2 frames, found 1"});
  expect_error(replace_all(kTwoJoint, "-1.5e1 2E-3 0 0 0 0 0 0 0", "1 2 3"), {":20:", "has 3 values, expected 9"});
  expect_error(replace_all(kTwoJoint, "40 50 60", "40 50 60 70"), {":19:", "more than the 9 values"});
  expect_error(replace_all(kTwoJoint, "40 50 60", "40 nan 60"), {":19:", "non-finite"});
  expect_error(replace_all(kTwoJoint, "40 50 60", "40 inf 60"), {"non-finite"});
  expect_error(replace_all(kTwoJoint, "40 50 60", "40 abc 60"), {"expected a number", "'abc'"});
  expect_error(replace_all(kTwoJoint, "OFFSET 0 10 0", "OFFSET 0 x 0"), {":8:", "expected a number"});
  expect_error(replace_all(kTwoJoint, "    }\n  }\n}\n", "    }\n  }\n"), {"unbalanced braces"});
  expect_error(replace_all(kTwoJoint, "Zrotation Yrotation Xrotation", "Zrotation Wrotation Xrotation"),
               {"unknown channel 'Wrotation'"});
  expect_error(replace_all(kTwoJoint, "Frames: 2", "Frames: -3"), {"frame count"});
  expect_error(replace_all(kTwoJoint, "Frame Time: 0.0333333", "Frame Time: 0"), {"Frame Time must be positive"});
  expect_error(replace_all(kTwoJoint, "CHANNELS 3 Zrotation Yrotation Xrotation", "CHANNELS 2 Zrotation Yrotation"),
               {"rotation channels"});
  expect_error(replace_all(kTwoJoint, "0 0 0 0 0 0 0\n", "0 0 0 0 0 0 0\n1 2 3 4 5 6 7 8 9\n"), {"more motion lines"});
  // Every prefix of a valid file fails cleanly (truncation anywhere), never crashes.
  const std::string full = kTwoJoint;
  for (size_t n = 0; n + 1 < full.size(); n += 7) {
    try {
      parse_bvh(full.substr(0, n), "cut.bvh");
    } catch (const InputError&) {
    }
  }
}

TEST(Bvh, AHugeFrameCountIsRefusedAsTruncatedWithoutAllocatingIt) {
  // A fuzzer finding: "Frames: 1458790331" used to size the channel matrix (175 GB) before reading a row, and
  // std::bad_alloc escaped without the file's name. The count is a claim checked against the rows the file holds.
  expect_error(replace_all(kTwoJoint, "Frames: 2", "Frames: 1458790331"),
               {"truncated motion", "header says 1458790331 frames, found 2"});
  expect_error(replace_all(kTwoJoint, "Frames: 2", "Frames: 2000000000"), {"truncated motion", "found 2"});
}

TEST(Bvh, TwoJointsOfOneNameAreRefusedNamingBothLines) {
  // Bone mapping is by name: a second "Arm" would silently receive the first one's rotations later.
  const std::string twice = replace_all(kTwoJoint, "    End Site\n    {\n      OFFSET 0 5 0\n    }\n",
                                        "    JOINT Arm\n    {\n      OFFSET 0 5 0\n      CHANNELS 0\n"
                                        "      End Site\n      {\n        OFFSET 0 1 0\n      }\n    }\n");
  expect_error(twice, {"'Arm' is used twice", "lines 6 and 10"});
  expect_error(replace_all(kTwoJoint, "JOINT Arm", "JOINT Hips"), {"'Hips' is used twice", "lines 2 and 6"});
  // An End Site is named after its joint; a real joint of the same name elsewhere stays legal.
  const Motion ok = parse_bvh(replace_all(kTwoJoint, "JOINT Arm", "JOINT Hips_end"), "ok.bvh");
  EXPECT_EQ(ok.skeleton.joints[1].name, "Hips_end");
}

TEST(Bvh, ByteOrderMarkAtTheStartIsSkipped) {
  const Motion m = parse_bvh(std::string("\xEF\xBB\xBF") + kTwoJoint, "bom.bvh");
  EXPECT_EQ(m.frames(), 2);
  EXPECT_EQ(parse_bvh(std::string("\xEF\xBB\xBF ") + kTwoJoint, "bom.bvh").frames(), 2);
}

TEST(Bvh, MissingFileNamesThePath) {
  try {
    read_bvh("/nonexistent/take.bvh");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/take.bvh"), std::string::npos);
  }
}

TEST(Bvh, WriteReadRoundTripIsExactToPrintedPrecision) {
  Motion m = parse_bvh(kTwoJoint);
  m.channels.resize(50, 9);
  for (int f = 0; f < 50; ++f)
    for (int c = 0; c < 9; ++c) m.channels(f, c) = std::sin(0.37 * f + 1.3 * c) * 170.0 + 1e-7 * c;
  const std::string text = format_bvh(m, 6);
  const Motion back = parse_bvh(text);
  ASSERT_EQ(back.frames(), 50);
  EXPECT_NEAR(back.frame_time, m.frame_time, 1e-12);
  EXPECT_LE((back.channels - m.channels).cwiseAbs().maxCoeff(), 0.5e-6 + 1e-12);
  EXPECT_EQ(format_bvh(back, 6), text);  // a second round trip changes nothing
  for (size_t j = 0; j < m.skeleton.joints.size(); ++j) {
    EXPECT_EQ(back.skeleton.joints[j].name, m.skeleton.joints[j].name);
    EXPECT_EQ(back.skeleton.joints[j].channels, m.skeleton.joints[j].channels);
  }
}

TEST(Bvh, MillionFrames) {
  std::string text = "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 3 Xrotation Yrotation Zrotation\n End Site\n {\n  OFFSET 0 1 0\n }\n}\n"
                     "MOTION\nFrames: 1000000\nFrame Time: 0.008333333\n";
  text.reserve(text.size() + 1000000 * 8);
  for (int f = 0; f < 1000000; ++f) text += "1 2 3.5\n";
  const Motion m = parse_bvh(text);
  EXPECT_EQ(m.frames(), 1000000);
  EXPECT_DOUBLE_EQ(m.channels(999999, 2), 3.5);
}

TEST(BvhRealData, ZeggsTakesParseWithTheDocumentedSkeleton) {
  COVERBAL_REQUIRE_SHARED(path, "zeggs/001_Neutral_0.bvh");
  const Motion m = read_bvh(path);
  EXPECT_EQ(m.frames(), 7286);
  EXPECT_NEAR(m.fps(), 60.0, 1e-3);
  const char* names[] = {"Hips", "Spine", "Spine2", "Spine3", "RightShoulder", "RightArm", "RightForeArm",
                         "RightHand", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand"};
  EXPECT_EQ(m.skeleton.real_joints().size(), 12u);
  for (const char* n : names) EXPECT_GE(m.skeleton.find(n), 0) << n;
  EXPECT_EQ(m.skeleton.joints[0].channels.size(), 6u);
  EXPECT_EQ((m.skeleton.joints[static_cast<size_t>(m.skeleton.find("RightForeArm"))].rotation_axes()),
            (std::vector<int>{2, 1, 0}));
  // Round trip of a real take.
  const Motion back = parse_bvh(format_bvh(m, 6));
  EXPECT_LE((back.channels - m.channels).cwiseAbs().maxCoeff(), 0.5e-6 + 1e-9);
}
