// SPDX-License-Identifier: GPL-3.0-or-later
// A thread that must wake on time (the paced output of `coverbal stream`: one pose every 33.3 ms) asks the system to
// run it ahead of ordinary work, as audio programs do, and to wake it to the millisecond. The thread that reads live
// input and computes the poses asks for the same one step lower (ThreadRole::kCompute): a pose the sender is due to
// send must have been computed, and under load a push at normal priority took three times as long (with a model of
// one take, a pose went out 16.9 ms late under 2x load with only the sender raised).
//
//  - Linux: SCHED_FIFO at a low real-time priority (kRealtimePriority, below what JACK and PipeWire give their audio
//    threads; the compute thread one below it). That needs the right to it: root, CAP_SYS_NICE, or an RLIMIT_RTPRIO at least as high (Debian: the
//    `audio` group's line in /etc/security/limits.d/audio.conf, or `ulimit -r`). Without it, the highest nice value
//    RLIMIT_NICE allows (not below -10), else the thread keeps its priority.
//  - macOS: the user-interactive quality-of-service class (SCHED_FIFO's priorities there are Mach base priorities,
//    below ordinary threads'; the compute thread: user-initiated). Never run: nothing here runs macOS code.
//  - Windows: THREAD_PRIORITY_TIME_CRITICAL (the compute thread: THREAD_PRIORITY_HIGHEST), and the system timer at
//    1 ms (timeBeginPeriod) for as long as the sender's ThreadPriority lives: without it a sleep wakes up to 15.6 ms
//    late.
// What was granted is said in words (for the log); nothing here throws.
#pragma once

#include <string>

namespace coverbal::cli {

constexpr int kRealtimePriority = 10;  // SCHED_FIFO priority (1-99 on Linux) of the sender

enum class ThreadRole { kSender, kCompute };

class ThreadPriority {
 public:
  explicit ThreadPriority(ThreadRole role = ThreadRole::kSender);  // raises the calling thread's priority
  ~ThreadPriority();
  ThreadPriority(const ThreadPriority&) = delete;
  ThreadPriority& operator=(const ThreadPriority&) = delete;
  const std::string& description() const { return description_; }

 private:
#ifdef _WIN32
  bool timer_period_ = false;  // timeBeginPeriod(1) took
#endif
  std::string description_;
};

}  // namespace coverbal::cli
