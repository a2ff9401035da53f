// SPDX-License-Identifier: GPL-3.0-or-later
// cli/process_pool.h with /bin/sh children: input in, records out on fd 3 (split across writes, delivered whole),
// the output's bounded tail, exit statuses, a program that cannot run (127, the reason in its output), a signal
// reaching the whole process group, stop_all on a child that ends on SIGTERM and on one that ignores it. Every wait
// is for an observable state (the child's exit), with a generous bound that only a hang would reach.
#include <gtest/gtest.h>

#if !defined(_WIN32)

#include <signal.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli/process_pool.h"

namespace coverbal::cli {
namespace {

class IgnoreSigpipe {
 public:
  IgnoreSigpipe() {
    struct sigaction ignore {};
    ignore.sa_handler = SIG_IGN;
    ::sigaction(SIGPIPE, &ignore, &previous_);
  }
  ~IgnoreSigpipe() { ::sigaction(SIGPIPE, &previous_, nullptr); }

 private:
  struct sigaction previous_ {};
};

std::vector<std::string> sh(const std::string& script) { return {"/bin/sh", "-c", script}; }

// Polls and reaps until child `id` has ended (at most 60 s: only a hang gets there). Returns its exit.
ChildSet::Exit wait_for_exit(ChildSet& set, int id, std::vector<std::string>& records) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  const ChildSet::RecordFn keep = [&](int from, const std::string& line) {
    if (from == id) records.push_back(line);
  };
  while (std::chrono::steady_clock::now() < until) {
    set.poll(50, keep);
    for (const ChildSet::Exit& e : set.reap(keep))
      if (e.id == id) return e;
  }
  ADD_FAILURE() << "child " << id << " did not end";
  return {};
}

TEST(ChildSet, InputInRecordsAndOutputOutExitStatus) {
  IgnoreSigpipe guard;
  ChildSet set;
  const int id = set.start(sh("read line; printf 'first half, ' >&3; printf 'second: %s\\n' \"$line\" >&3; "
                              "echo 'to the output'; echo 'and errors' >&2; printf 'two\\nthree\\n' >&3; exit 3"),
                           {});
  EXPECT_TRUE(set.running(id));
  EXPECT_GT(set.pid(id), 0);
  ASSERT_TRUE(set.write(id, "hello\n"));
  std::vector<std::string> records;
  const ChildSet::Exit e = wait_for_exit(set, id, records);
  EXPECT_EQ(records, (std::vector<std::string>{"first half, second: hello", "two", "three"}));
  ASSERT_TRUE(WIFEXITED(e.status));
  EXPECT_EQ(WEXITSTATUS(e.status), 3);
  EXPECT_NE(set.tail(id).find("to the output"), std::string::npos);
  EXPECT_NE(set.tail(id).find("and errors"), std::string::npos);
  EXPECT_FALSE(set.running(id));
  EXPECT_EQ(set.pid(id), -1);
  EXPECT_EQ(set.running_count(), 0u);
}

TEST(ChildSet, ClosingTheInputEndsAReader) {
  IgnoreSigpipe guard;
  ChildSet set;
  const int id = set.start(sh("while read line; do echo \"got $line\" >&3; done; echo eof >&3"), {});
  ASSERT_TRUE(set.write(id, "a\nb\n"));
  set.close_input(id);
  EXPECT_FALSE(set.input_open(id));
  EXPECT_FALSE(set.write(id, "late\n"));
  std::vector<std::string> records;
  const ChildSet::Exit e = wait_for_exit(set, id, records);
  EXPECT_EQ(records, (std::vector<std::string>{"got a", "got b", "eof"}));
  EXPECT_TRUE(WIFEXITED(e.status) && WEXITSTATUS(e.status) == 0);
}

TEST(ChildSet, TheTailKeepsTheEndOfALongOutput) {
  IgnoreSigpipe guard;
  ChildSet set(ChildSet::Options{100, 3});
  const int id = set.start(sh("i=0; while [ $i -lt 400 ]; do echo \"line $i\"; i=$((i+1)); done; echo LAST"), {});
  std::vector<std::string> records;
  wait_for_exit(set, id, records);
  EXPECT_LE(set.tail(id).size(), 100u);
  EXPECT_EQ(set.tail(id).substr(set.tail(id).size() - 5), "LAST\n");
}

TEST(ChildSet, AProgramThatCannotRunExits127WithTheReason) {
  IgnoreSigpipe guard;
  ChildSet set;
  const int id = set.start({"/nonexistent/blender", "-b"}, {});
  std::vector<std::string> records;
  const ChildSet::Exit e = wait_for_exit(set, id, records);
  ASSERT_TRUE(WIFEXITED(e.status));
  EXPECT_EQ(WEXITSTATUS(e.status), 127);
  EXPECT_NE(set.tail(id).find("cannot run /nonexistent/blender"), std::string::npos) << set.tail(id);
}

TEST(ChildSet, ASignalReachesTheWholeProcessGroup) {
  IgnoreSigpipe guard;
  ChildSet set;
  // The shell starts a grandchild that holds the record pipe open and reports its pid; killing only the shell
  // would leave it running (and the pipe open).
  const int id = set.start(sh("sleep 300 & echo \"grandchild $!\" >&3; wait"), {});
  std::vector<std::string> records;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (records.empty() && std::chrono::steady_clock::now() < until)
    set.poll(50, [&](int, const std::string& line) { records.push_back(line); });
  ASSERT_EQ(records.size(), 1u);
  const pid_t grandchild = std::stoi(records[0].substr(records[0].find(' ') + 1));
  set.signal(id, SIGKILL);
  const ChildSet::Exit e = wait_for_exit(set, id, records);
  EXPECT_TRUE(WIFSIGNALED(e.status) && WTERMSIG(e.status) == SIGKILL);
  // The grandchild got it too: it is gone (or, in a container whose init reaps nothing, a zombie), never still
  // sleeping.
  bool gone = false;
  for (auto t = std::chrono::steady_clock::now(); !gone && std::chrono::steady_clock::now() < t + std::chrono::seconds(60);) {
    gone = ::kill(grandchild, 0) != 0;
#if defined(__linux__)
    if (!gone) {
      char state = '?';
      if (FILE* f = std::fopen(("/proc/" + std::to_string(grandchild) + "/stat").c_str(), "r")) {
        int pid = 0;
        char name[256];
        if (std::fscanf(f, "%d %255s %c", &pid, name, &state) != 3) state = '?';
        std::fclose(f);
      }
      gone = state == 'Z';
    }
#endif
    if (!gone) set.poll(20, nullptr);
  }
  EXPECT_TRUE(gone) << "the grandchild " << grandchild << " survived the group's SIGKILL";
}

// Starts a shell with `trap_action` for SIGTERM, waits for it to say it is up. Returns its id.
int start_trapping(ChildSet& set, const std::string& trap_action) {
  const int id = set.start(sh("trap '" + trap_action + "' TERM; echo up >&3; while :; do sleep 0.05; done"), {});
  bool up = false;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!up && std::chrono::steady_clock::now() < until)
    set.poll(50, [&](int, const std::string& line) { up = up || line == "up"; });
  EXPECT_TRUE(up) << "the child must be up (its trap set) before the stop";
  return id;
}

TEST(ChildSet, StopAllEndsAChildOnSigterm) {
  IgnoreSigpipe guard;
  ChildSet set;
  const int id = start_trapping(set, "echo bye >&3; exit 0");
  std::vector<std::string> records;
  set.stop_all(60, [&](int, const std::string& line) { records.push_back(line); });  // returns once it ended
  EXPECT_FALSE(set.running(id));
  EXPECT_EQ(records, (std::vector<std::string>{"bye"}));  // it ran its trap: SIGTERM, not the SIGKILL after the grace
}

TEST(ChildSet, StopAllKillsAChildThatIgnoresSigtermAfterTheGrace) {
  IgnoreSigpipe guard;
  ChildSet set;
  const int id = start_trapping(set, "");
  set.stop_all(0.2, nullptr);
  EXPECT_FALSE(set.running(id));
  EXPECT_EQ(set.running_count(), 0u);
}

TEST(ChildSet, UnknownIdsAreRefused) {
  ChildSet set;
  EXPECT_THROW(set.running(0), std::out_of_range);
  EXPECT_THROW(set.start({}, {}), std::invalid_argument);
}

}  // namespace
}  // namespace coverbal::cli

#else

TEST(ChildSet, PosixOnly) { GTEST_SKIP() << "coverbal bake's process pool is POSIX (docs/platforms.md)"; }

#endif
