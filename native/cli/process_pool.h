// SPDX-License-Identifier: GPL-3.0-or-later
// Child processes that talk over pipes (POSIX: Linux, macOS): the process side of coverbal bake's pool of
// Blenders (cli/cmd_bake.cpp keeps what each child bakes).
//
// Each child runs in its own process group, so a signal to the group reaches whatever it started and the
// terminal's Ctrl-C reaches only this process. It gets three pipes: its standard input (written here), its standard
// output and error together (kept as a tail of at most Options::tail_bytes, for messages about it), and file
// descriptor Options::record_fd (read line by line: the records). Reads never block: poll() waits at most a timeout
// for output of any child. A child that stops reading its input makes write() fail, not this process: the caller
// ignores SIGPIPE while it runs children (coverbal bake does).
#pragma once

#if !defined(_WIN32)

#include <sys/types.h>

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace coverbal::cli {

class ChildSet {
 public:
  struct Options {
    std::size_t tail_bytes = 6000;  // of each child's own output
    int record_fd = 3;              // the child's end of the record pipe
  };
  // A record line (without its '\n') from child `id`.
  using RecordFn = std::function<void(int id, const std::string& line)>;
  struct Exit {
    int id = -1;
    int status = 0;  // as waitpid gives it (describe with WIFEXITED / WTERMSIG ...)
  };

  ChildSet() : ChildSet(Options{}) {}
  explicit ChildSet(Options options);
  ~ChildSet();  // SIGKILL to every group still running, then reaped: no zombie, no leaked descriptor
  ChildSet(const ChildSet&) = delete;
  ChildSet& operator=(const ChildSet&) = delete;

  // Starts argv[0] (a path: PATH is not searched) with argv and env. Returns the child's id (0, 1, ...). Throws
  // std::runtime_error when a pipe or fork fails; a program that cannot be executed exits 127 with the reason in
  // its output.
  int start(const std::vector<std::string>& argv, const std::vector<std::string>& env);
  // To the child's standard input; false when it is closed or the child no longer reads it.
  bool write(int id, const std::string& text);
  void close_input(int id);
  bool input_open(int id) const;
  // A signal to the child's process group (nothing if it has been reaped).
  void signal(int id, int sig);

  // Waits up to timeout_ms for output of any running child and reads what is there; complete record lines go to
  // on_record. With nothing to wait for it returns after the timeout.
  void poll(int timeout_ms, const RecordFn& on_record);
  // The children that have ended since the last call, each with its remaining output read first (its last
  // records delivered) and its pipes closed.
  std::vector<Exit> reap(const RecordFn& on_record);
  // Closes every input and waits up to grace_s for the children to end (reading their output), then SIGKILL.
  void wait_all(double grace_s, const RecordFn& on_record);
  // SIGTERM to every running group, then wait_all(grace_s).
  void stop_all(double grace_s, const RecordFn& on_record);

  bool running(int id) const;
  std::size_t running_count() const;
  pid_t pid(int id) const;                  // -1 once reaped
  const std::string& tail(int id) const;    // the child's own output, at most tail_bytes of its end

 private:
  struct Child {
    pid_t pid = -1;
    int in_fd = -1, rec_fd = -1, out_fd = -1;
    std::string rec_buf, tail;
  };
  void drain(int id, bool records, const RecordFn& on_record);
  Child& at(int id);
  const Child& at(int id) const;

  Options options_;
  std::vector<Child> children_;  // by id; reaped ones keep their tail
};

}  // namespace coverbal::cli

#endif  // !_WIN32
