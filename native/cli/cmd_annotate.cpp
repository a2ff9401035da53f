// SPDX-License-Identifier: GPL-3.0-or-later
// coverbal annotate TAKE.bvh: the automatic annotation of a take (motion/annotation.h) and its segments.
#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <ostream>
#include <sstream>

#include "cli/args.h"
#include "cli/command.h"
#include "common/atomic_file.h"
#include "model/training.h"
#include "motion/annotation.h"
#include "motion/bvh.h"

namespace coverbal::cli {
namespace {

std::string printf_line(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string printf_line(const char* format, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, format);
  std::vsnprintf(buf, sizeof buf, format, ap);
  va_end(ap);
  return buf;
}

int run(const Args& args, Io& io) {
  if (args.positionals().size() != 1) throw UsageError("expected one BVH file");
  const std::string path = args.positionals()[0];
  const double fps = args.get_double("fps", model::TrainOptions{}.fps);
  if (!(fps > 0)) throw UsageError("--fps must be positive");
  motion::AnnotationConfig config;
  config.threshold = args.get_double("threshold", config.threshold);
  config.left_wrist = args.get("left-wrist");
  config.right_wrist = args.get("right-wrist");
  try {
    if (args.has("scheme")) config.scheme = motion::parse_annotation_scheme(args.get("scheme"));
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const std::vector<std::string> names = motion::label_names(config);
  const size_t K = names.size();

  const motion::Motion m = motion::resample(motion::read_bvh(path), fps);
  const motion::Annotation a = motion::annotate(m, config, path);

  std::vector<int> counts(K, 0), frames(K, 0), shortest(K, 1 << 30), longest(K, 0);
  for (const auto& s : a.segments) {
    const auto l = static_cast<size_t>(s.label);
    counts[l]++;
    frames[l] += s.length;
    shortest[l] = std::min(shortest[l], s.length);
    longest[l] = std::max(longest[l], s.length);
  }
  io.out << printf_line("%s: %d frames at %.4g fps, %s, threshold %.3g\n", path.c_str(), m.frames(), fps,
                        motion::annotation_scheme_name(config.scheme), config.threshold);
  for (size_t l = 0; l < K; ++l) {
    if (counts[l] == 0) {
      io.out << printf_line("  %-14s 0 segments\n", names[l].c_str());
      continue;
    }
    io.out << printf_line("  %-14s %3d segments, %5.1f%% of frames, %.3f s to %.3f s (mean %.2f s)\n", names[l].c_str(),
                          counts[l], 100.0 * frames[l] / std::max(1, m.frames()), shortest[l] / fps, longest[l] / fps,
                          frames[l] / fps / counts[l]);
  }
  if (args.has("output")) {
    std::ostringstream os;
    os << "label,start,length,start_s,duration_s\n";
    for (const auto& s : a.segments)
      os << s.label << ',' << s.start << ',' << s.length << ',' << s.start / fps << ',' << s.length / fps << '\n';
    write_file_atomically(args.get("output"), os.str());
  }
  if (args.has("frames")) {
    std::ostringstream os;
    os << "frame,time_s,label,lift_left,lift_right,wrist_speed\n";
    for (int f = 0; f < m.frames(); ++f)
      os << f << ',' << f / fps << ',' << a.labels[static_cast<size_t>(f)] << ',' << a.lift(f, 0) << ',' << a.lift(f, 1)
         << ',' << a.wrist_speed(f) << '\n';
    write_file_atomically(args.get("frames"), os.str());
  }
  return kOk;
}

const CommandRegistration reg({
    "annotate",
    "label a BVH take by its annotation scheme (the paper's wrist height by default)",
    "TAKE.bvh [--fps 15] [--scheme " + motion::annotation_scheme_names("|") + "] [-o segments.csv] [--frames labels.csv]",
    "Labels every frame gesture/non-gesture by wrist height (Chiu & Marsella 2014), or by another annotation\n"
    "scheme, and prints the segment statistics. --frames writes a label track `coverbal generate --labels-in`\n"
    "reads.",
    {
        {"fps", 0, true, false, "annotation frame rate (default 15, the paper's)", "FPS"},
        {"threshold", 0, true, false, "wrist lift threshold, fraction of arm length (default 0.25)", "X"},
        {"scheme", 0, true, false, "annotation scheme: " + motion::annotation_scheme_names() + " (default " +
                                       motion::annotation_schemes().front().name + ")", "SCHEME"},
        {"left-wrist", 0, true, false, "left wrist joint name (default: found by name)", "NAME"},
        {"right-wrist", 0, true, false, "right wrist joint name (default: found by name)", "NAME"},
        {"output", 'o', true, false, "write segments as CSV (label,start,length,start_s,duration_s)", "FILE"},
        {"frames", 0, true, false, "write per-frame labels and wrist lifts as CSV", "FILE"},
    },
    &run,
});

}  // namespace
}  // namespace coverbal::cli
