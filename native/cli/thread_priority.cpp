// SPDX-License-Identifier: GPL-3.0-or-later
#include "cli/thread_priority.h"

#include <algorithm>
#include <cerrno>
#include <cstring>

#ifdef _WIN32
#include <windows.h>
#include <timeapi.h>
#else
#include <pthread.h>
#ifdef __APPLE__
#include <pthread/qos.h>
#endif
#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>
#ifdef __linux__
#include <sys/syscall.h>
#endif
#endif

namespace coverbal::cli {

#ifdef _WIN32

ThreadPriority::ThreadPriority(ThreadRole role) {
  const bool sender = role == ThreadRole::kSender;
  if (sender) timer_period_ = timeBeginPeriod(1) == TIMERR_NOERROR;
  const bool raised =
      SetThreadPriority(GetCurrentThread(), sender ? THREAD_PRIORITY_TIME_CRITICAL : THREAD_PRIORITY_HIGHEST) != 0;
  description_ = std::string(raised ? (sender ? "time-critical priority" : "highest priority")
                                    : "normal priority (SetThreadPriority failed)");
  if (sender) description_ += timer_period_ ? ", 1 ms timer" : ", default timer (timeBeginPeriod failed)";
}

ThreadPriority::~ThreadPriority() {
  if (timer_period_) timeEndPeriod(1);
}

#elif defined(__APPLE__)

// Darwin's SCHED_FIFO priorities are Mach base priorities, where ordinary threads sit at 31: SCHED_FIFO 10 would run
// the thread below them. The quality-of-service class for work the user is waiting on is what macOS schedules first
// (and time-critical timers coalesce least); any user may ask for it.
ThreadPriority::ThreadPriority(ThreadRole role) {
  const bool sender = role == ThreadRole::kSender;
  const int rc = pthread_set_qos_class_self_np(sender ? QOS_CLASS_USER_INTERACTIVE : QOS_CLASS_USER_INITIATED, 0);
  const std::string qos = sender ? "user-interactive" : "user-initiated";
  description_ = rc == 0 ? qos + " quality of service"
                         : "normal priority (no " + qos + " QoS: " + std::strerror(rc) + ")";
}

ThreadPriority::~ThreadPriority() = default;

#else

constexpr int kNiceFloor = 10;  // never asks for a nice value below -10 (where the desktop's own threads sit)

ThreadPriority::ThreadPriority(ThreadRole role) {
  sched_param param{};
  param.sched_priority = std::clamp(kRealtimePriority - (role == ThreadRole::kCompute ? 1 : 0),
                                    sched_get_priority_min(SCHED_FIFO), sched_get_priority_max(SCHED_FIFO));
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  if (rc == 0) {
    description_ = "real-time priority (SCHED_FIFO " + std::to_string(param.sched_priority) + ")";
    return;
  }
  description_ = std::string("normal priority (no real-time scheduling: ") + std::strerror(rc) + ")";
#ifdef __linux__
  // Linux keeps a nice value per thread: the best RLIMIT_NICE allows (20 - rlim_cur), if better than 0.
  rlimit limit{};
  if (getrlimit(RLIMIT_NICE, &limit) == 0 && (limit.rlim_cur == RLIM_INFINITY || limit.rlim_cur > 20)) {
    const int best = limit.rlim_cur == RLIM_INFINITY ? -20 : 20 - static_cast<int>(std::min<rlim_t>(limit.rlim_cur, 40));
    const int nice = std::max(best, -kNiceFloor);
    const auto tid = static_cast<id_t>(syscall(SYS_gettid));
    if (setpriority(PRIO_PROCESS, tid, nice) == 0) description_ += ", nice " + std::to_string(nice);
  }
#endif
}

ThreadPriority::~ThreadPriority() = default;

#endif

}  // namespace coverbal::cli
