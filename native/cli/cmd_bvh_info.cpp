// SPDX-License-Identifier: GPL-3.0-or-later
// coverbal bvh-info TAKE.bvh: what a BVH file holds (hierarchy, channels, frames, units, detected wrists).
#include <cstdio>
#include <ostream>

#include "cli/args.h"
#include "cli/command.h"
#include "motion/annotation.h"
#include "motion/bvh.h"

namespace coverbal::cli {
namespace {

int run(const Args& args, Io& io) {
  if (args.positionals().size() != 1) throw UsageError("expected one BVH file");
  const std::string path = args.positionals()[0];
  const motion::Motion m = motion::read_bvh(path);
  const auto& sk = m.skeleton;
  char buf[512];
  std::snprintf(buf, sizeof buf, "frames: %d\nframe time: %.9g s (%.4f fps)\nduration: %.3f s\njoints: %zu (+%zu end sites)\nchannels: %d\n",
                m.frames(), m.frame_time, m.fps(), m.duration(), sk.real_joints().size(),
                sk.joints.size() - sk.real_joints().size(), sk.channel_count);
  io.out << "file: " << path << "\n" << buf;
  for (size_t j = 0; j < sk.joints.size(); ++j) {
    const auto& jt = sk.joints[j];
    int depth = 0;
    for (int p = jt.parent; p >= 0; p = sk.joints[static_cast<size_t>(p)].parent) ++depth;
    std::string line(static_cast<size_t>(2 * depth), ' ');
    line += jt.end_site ? "(end site)" : jt.name;
    std::snprintf(buf, sizeof buf, "  %-32s offset (%8.3f %8.3f %8.3f)", line.c_str(), jt.offset.x(), jt.offset.y(),
                  jt.offset.z());
    io.out << buf;
    for (auto c : jt.channels) io.out << " " << motion::channel_name(c);
    io.out << "\n";
  }
  for (bool left : {true, false}) {
    const int w = motion::find_wrist(sk, left);
    if (w < 0) {
      io.out << (left ? "left" : "right") << " wrist: not found\n";
      continue;
    }
    const auto arm = motion::make_arm_chain(sk, w);
    std::snprintf(buf, sizeof buf, "%s wrist: %s (upper arm %s, arm length %.3f)\n", left ? "left" : "right",
                  sk.joints[static_cast<size_t>(w)].name.c_str(), sk.joints[static_cast<size_t>(arm.shoulder)].name.c_str(),
                  arm.length);
    io.out << buf;
  }
  return kOk;
}

const CommandRegistration reg({
    "bvh-info",
    "describe a BVH file (hierarchy, channels, frames, wrists)",
    "TAKE.bvh",
    "Prints the hierarchy, channel layout, frame count, frame rate and the wrist joints the annotation\n"
    "would use.",
    {},
    &run,
});

}  // namespace
}  // namespace coverbal::cli
