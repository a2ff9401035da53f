// SPDX-License-Identifier: GPL-3.0-or-later
// Where `coverbal stream` sends its poses, one frame at a time, named through a bone map (stream/bone_frames.h):
//   -  or FILE          JSON lines: {"frame": j, "time_s": j / fps, "label": l, "decided_s": audio seconds read when
//                       it was final, "bones": {"NAME": [px, py, pz, qx, qy, qz, qw], ...}} (skeleton space)
//   vmc://HOST:PORT     the VMC protocol over OSC/UDP (humanoid space: T-pose relative, Unity's frame), one bundle per frame: /VMC/Ext/OK 1,
//                       /VMC/Ext/T time, /VMC/Ext/Root/Pos "root" at the origin, /VMC/Ext/Bone/Pos NAME px py pz
//                       qx qy qz qw per bone. Port 39539 is what VMC receivers listen on by default.
//   osc://HOST:PORT     plain OSC (skeleton space), one bundle per frame: /coverbal/frame j time label decided,
//                       /coverbal/bone NAME px py pz qx qy qz qw per bone
// OSC goes through liblo (Debian's on Linux; built static from Debian's source for Windows and macOS,
// scripts/platforms/deps.sh); a build without it (COVERBAL_HAVE_LIBLO unset) refuses the two OSC forms saying so.
#pragma once

#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "stream/bone_frames.h"

namespace coverbal::cli {

struct StreamFrame {
  long frame = 0;
  double time_s = 0;
  int label = 0;
  double decided_s = 0;
};

class PoseSink {
 public:
  virtual ~PoseSink() = default;
  virtual void send(const StreamFrame& frame, const std::vector<stream::BonePose>& bones) = 0;
  virtual void finish() {}
};

struct OutputTarget {
  enum Kind { kJsonLines, kVmc, kOsc } kind = kJsonLines;
  std::string path = "-";   // JSON lines: "-" is standard output
  std::string host, port;   // OSC
  stream::BoneSpace space() const { return kind == kVmc ? stream::BoneSpace::kHumanoid : stream::BoneSpace::kSkeleton; }
};

// Sends each frame at its own time plus a delay after the clock's start (the wall-clock time the first sample
// arrived): a steady frame rate for receivers that draw what they get, where the stream releases frames in bursts (two
// 30 fps frames per 15 fps model frame, decided together). With the session's send delay (its latency and a margin
// for compute) as the delay every frame is decided before it is due unless a push outlasts the margin; one that is
// not goes at once. A worker thread does the sending, at raised priority
// (cli/thread_priority.h).
//
// How late each frame went out (sent - due, measured before the send) is kept in a histogram of kPacingBin bins, so
// that the figures cost no allocation however long the stream runs: the interval between two sends deviates from
// theirs due by the difference of their lateness.
struct PacingStats {
  long frames = 0;
  double late_p50_s = 0, late_p99_s = 0, late_max_s = 0;       // sent - due
  double interval_p99_s = 0, interval_max_s = 0;               // |interval - due interval|, consecutive frames
  std::string priority;                                        // what the sending thread was granted
};

class PacedSink final : public PoseSink {
 public:
  explicit PacedSink(std::unique_ptr<PoseSink> inner);
  ~PacedSink() override;
  // Before the first send.
  void start(std::chrono::steady_clock::time_point clock_start, double delay_s);
  void send(const StreamFrame& frame, const std::vector<stream::BonePose>& bones) override;
  // Sends the rest at their times, then finishes the inner sink; rethrows what a send threw.
  void finish() override;
  PacingStats stats() const;

 private:
  struct Item {
    StreamFrame frame;
    std::vector<stream::BonePose> bones;
  };
  void run();
  std::unique_ptr<PoseSink> inner_;
  std::chrono::steady_clock::time_point start_;
  double delay_s_ = 0;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Item> queue_;
  bool finishing_ = false, started_ = false;
  // Lateness and interval deviation histograms: bin k holds [k, k + 1) x kPacingBin s, the last everything above.
  static constexpr double kPacingBin = 25e-6;
  static constexpr int kPacingBins = 4000;  // 0-100 ms
  std::vector<long> late_hist_, interval_hist_;
  long sent_ = 0;
  double late_max_ = 0, interval_max_ = 0, previous_late_ = 0;
  std::string priority_;
  std::exception_ptr error_;
  std::thread thread_;
};

// "-", a file, vmc://HOST:PORT or osc://HOST:PORT; std::invalid_argument for a URL without host or port.
OutputTarget parse_output_target(const std::string& text);
bool osc_available();
// std::invalid_argument for OSC in a build without liblo; InputError naming the file or address that cannot be used.
std::unique_ptr<PoseSink> open_sink(const OutputTarget& target, std::ostream& standard_output);

}  // namespace coverbal::cli
