// SPDX-License-Identifier: GPL-3.0-or-later
#include "cli/process_pool.h"

#if !defined(_WIN32)

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>
#include <thread>
#include <utility>

namespace coverbal::cli {
namespace {

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// pipe2(fds, O_CLOEXEC) where the system has it (Linux); pipe + FD_CLOEXEC on macOS, where no other thread
// of this program spawns processes, so the two steps cannot leak a descriptor into a child.
int pipe_cloexec(int fds[2]) {
#if defined(__APPLE__)
  if (::pipe(fds) != 0) return -1;
  for (int i = 0; i < 2; ++i) ::fcntl(fds[i], F_SETFD, FD_CLOEXEC);
  return 0;
#else
  return ::pipe2(fds, O_CLOEXEC);
#endif
}

void close_fd(int& fd) {
  if (fd >= 0) ::close(fd);
  fd = -1;
}

}  // namespace

ChildSet::ChildSet(Options options) : options_(options) {}

ChildSet::~ChildSet() {
  for (Child& c : children_) {
    close_fd(c.in_fd);
    close_fd(c.rec_fd);
    close_fd(c.out_fd);
    if (c.pid > 0) {
      ::kill(-c.pid, SIGKILL);
      ::waitpid(c.pid, nullptr, 0);
      c.pid = -1;
    }
  }
}

ChildSet::Child& ChildSet::at(int id) {
  if (id < 0 || static_cast<std::size_t>(id) >= children_.size()) throw std::out_of_range("ChildSet: no child " + std::to_string(id));
  return children_[static_cast<std::size_t>(id)];
}
const ChildSet::Child& ChildSet::at(int id) const { return const_cast<ChildSet*>(this)->at(id); }

int ChildSet::start(const std::vector<std::string>& argv_in, const std::vector<std::string>& env_in) {
  if (argv_in.empty()) throw std::invalid_argument("ChildSet::start: no program");
  int in[2], rec[2], out[2];
  if (pipe_cloexec(in) != 0) throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  if (pipe_cloexec(rec) != 0) {
    ::close(in[0]), ::close(in[1]);
    throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  }
  if (pipe_cloexec(out) != 0) {
    ::close(in[0]), ::close(in[1]), ::close(rec[0]), ::close(rec[1]);
    throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  }
  // Everything the child needs is prepared before fork: after it, only async-signal-safe calls.
  std::vector<std::string> argv = argv_in, env = env_in;
  std::vector<char*> cargv, cenv;
  for (auto& a : argv) cargv.push_back(a.data());
  cargv.push_back(nullptr);
  for (auto& e : env) cenv.push_back(e.data());
  cenv.push_back(nullptr);
  const std::string cannot = "cannot run " + argv[0] + ": ";
  const int record_fd = options_.record_fd;

  const pid_t pid = ::fork();
  if (pid < 0) {
    const int e = errno;
    for (int fd : {in[0], in[1], rec[0], rec[1], out[0], out[1]}) ::close(fd);
    throw std::runtime_error(std::string("fork: ") + std::strerror(e));
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    ::signal(SIGPIPE, SIG_DFL);
    ::dup2(in[0], 0);
    ::dup2(out[1], 1);
    ::dup2(out[1], 2);
    ::dup2(rec[1], record_fd);  // dup2 clears close-on-exec on the copies
    ::execve(cargv[0], cargv.data(), cenv.data());
    const char* why = std::strerror(errno);
    (void)!::write(2, cannot.data(), cannot.size());
    (void)!::write(2, why, std::strlen(why));
    (void)!::write(2, "\n", 1);
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also here: no race with a signal sent before the child ran
  ::close(in[0]);
  ::close(rec[1]);
  ::close(out[1]);
  Child c;
  c.pid = pid;
  c.in_fd = in[1];
  c.rec_fd = rec[0];
  c.out_fd = out[0];
  ::fcntl(c.rec_fd, F_SETFL, O_NONBLOCK);
  ::fcntl(c.out_fd, F_SETFL, O_NONBLOCK);
  children_.push_back(std::move(c));
  return static_cast<int>(children_.size()) - 1;
}

bool ChildSet::write(int id, const std::string& text) {
  Child& c = at(id);
  std::size_t done = 0;
  while (c.in_fd >= 0 && done < text.size()) {
    const ssize_t n = ::write(c.in_fd, text.data() + done, text.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else {
      close_fd(c.in_fd);  // the child stopped reading (EPIPE): it is ending, and reap() will say how
      return false;
    }
  }
  return done == text.size();
}

void ChildSet::close_input(int id) { close_fd(at(id).in_fd); }
bool ChildSet::input_open(int id) const { return at(id).in_fd >= 0; }

void ChildSet::signal(int id, int sig) {
  const Child& c = at(id);
  if (c.pid > 0) ::kill(-c.pid, sig);
}

bool ChildSet::running(int id) const { return at(id).pid > 0; }
pid_t ChildSet::pid(int id) const { return at(id).pid; }
const std::string& ChildSet::tail(int id) const { return at(id).tail; }

std::size_t ChildSet::running_count() const {
  std::size_t n = 0;
  for (const Child& c : children_) n += c.pid > 0;
  return n;
}

void ChildSet::drain(int id, bool records, const RecordFn& on_record) {
  Child& c = at(id);
  int& fd = records ? c.rec_fd : c.out_fd;
  char buf[8192];
  while (fd >= 0) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n > 0) {
      if (records) {
        c.rec_buf.append(buf, static_cast<std::size_t>(n));
        for (std::size_t nl; (nl = c.rec_buf.find('\n')) != std::string::npos;) {
          const std::string line = c.rec_buf.substr(0, nl);
          c.rec_buf.erase(0, nl + 1);
          if (on_record) on_record(id, line);
        }
      } else {
        c.tail.append(buf, static_cast<std::size_t>(n));
        if (c.tail.size() > options_.tail_bytes) c.tail.erase(0, c.tail.size() - options_.tail_bytes);
      }
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
    close_fd(fd);  // end of file (or an error: the same here)
  }
}

void ChildSet::poll(int timeout_ms, const RecordFn& on_record) {
  std::vector<pollfd> fds;
  std::vector<std::pair<int, bool>> owner;  // child id, is records
  for (std::size_t k = 0; k < children_.size(); ++k) {
    const Child& c = children_[k];
    if (c.rec_fd >= 0) fds.push_back({c.rec_fd, POLLIN, 0}), owner.emplace_back(static_cast<int>(k), true);
    if (c.out_fd >= 0) fds.push_back({c.out_fd, POLLIN, 0}), owner.emplace_back(static_cast<int>(k), false);
  }
  if (fds.empty()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));  // nothing to read: only time to pass
    return;
  }
  const int n = ::poll(fds.data(), fds.size(), timeout_ms);
  if (n <= 0) return;
  for (std::size_t i = 0; i < fds.size(); ++i)
    if (fds[i].revents & (POLLIN | POLLHUP | POLLERR)) drain(owner[i].first, owner[i].second, on_record);
}

std::vector<ChildSet::Exit> ChildSet::reap(const RecordFn& on_record) {
  std::vector<Exit> out;
  for (std::size_t k = 0; k < children_.size(); ++k) {
    Child& c = children_[k];
    if (c.pid <= 0) continue;
    int status = 0;
    if (::waitpid(c.pid, &status, WNOHANG) != c.pid) continue;
    const int id = static_cast<int>(k);
    drain(id, true, on_record);
    drain(id, false, on_record);
    close_fd(c.rec_fd);
    close_fd(c.out_fd);
    close_fd(c.in_fd);
    c.pid = -1;
    out.push_back({id, status});
  }
  return out;
}

void ChildSet::wait_all(double grace_s, const RecordFn& on_record) {
  for (Child& c : children_) close_fd(c.in_fd);
  const double until = now_s() + grace_s;
  for (;;) {
    bool any = false;
    for (std::size_t k = 0; k < children_.size(); ++k) {
      Child& c = children_[k];
      if (c.pid <= 0) continue;
      int status = 0;
      if (::waitpid(c.pid, &status, WNOHANG) == c.pid) {
        drain(static_cast<int>(k), true, on_record);  // what it wrote before it ended
        drain(static_cast<int>(k), false, on_record);
        c.pid = -1;
      } else {
        any = true;
        drain(static_cast<int>(k), true, on_record);
        drain(static_cast<int>(k), false, on_record);
      }
    }
    if (!any) break;
    if (now_s() > until) {
      for (Child& c : children_)
        if (c.pid > 0) ::kill(-c.pid, SIGKILL);
      for (std::size_t k = 0; k < children_.size(); ++k) {
        Child& c = children_[k];
        if (c.pid <= 0) continue;
        ::waitpid(c.pid, nullptr, 0);
        drain(static_cast<int>(k), true, on_record);
        drain(static_cast<int>(k), false, on_record);
        c.pid = -1;
      }
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  for (Child& c : children_) {
    close_fd(c.in_fd);
    close_fd(c.rec_fd);
    close_fd(c.out_fd);
  }
}

void ChildSet::stop_all(double grace_s, const RecordFn& on_record) {
  for (Child& c : children_) {
    close_fd(c.in_fd);
    if (c.pid > 0) ::kill(-c.pid, SIGTERM);
  }
  wait_all(grace_s, on_record);
}

}  // namespace coverbal::cli

#endif  // !_WIN32
