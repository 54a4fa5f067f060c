#pragma once
// A child process that is guaranteed to be running when a test signals it (test helper): it
// starts stopped (SIGSTOP before exec) and the test lets it run in short slices, freezing it
// (SIGSTOP, then waitpid WUNTRACED) after each one to read its progress (rows or runs in its
// output file). It is signalled only while frozen, so it cannot have finished in between (no
// race with the clock on a busy machine: a slower machine only takes more slices). A child that
// exits inside the slices (a job shorter than a few slices) makes run_until() return -1, and the
// test fails saying so.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <functional>
#include <string>
#include <thread>
#include <vector>

namespace ptsim::testing {

class FrozenChild {
 public:
  // `argv`: the program and its arguments (stdout and stderr go to /dev/null); `progress`: what
  // the child has done so far (e.g. the rows in its file), read while it is frozen.
  FrozenChild(std::vector<std::string> argv, std::function<long()> progress)
      : progress_(std::move(progress)) {
    std::vector<char*> args;
    for (auto& a : argv) args.push_back(a.data());
    args.push_back(nullptr);
    pid_ = fork();
    if (pid_ == 0) {
      const int devnull = open("/dev/null", O_WRONLY);
      dup2(devnull, 1);
      dup2(devnull, 2);
      // A stopped process whose process group becomes orphaned gets SIGHUP (POSIX): when the
      // shell that started the test exits while the test runs on (ctest in the background),
      // the frozen child would die of it. It ignores SIGHUP (inherited across exec).
      signal(SIGHUP, SIG_IGN);
      raise(SIGSTOP);
      execv(args[0], args.data());
      _exit(127);
    }
    int status = 0;
    waitpid(pid_, &status, WUNTRACED);
    frozen_ = WIFSTOPPED(status);
  }
  ~FrozenChild() {
    if (!reaped_) {
      ::kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  FrozenChild(const FrozenChild&) = delete;
  FrozenChild& operator=(const FrozenChild&) = delete;

  // Runs the child slice by slice until progress() >= `target` and returns the progress, the
  // child frozen; -1 if it exited first. Longer slices cost fewer progress reads (each one an
  // h5dump process) for a child whose steps are long.
  long run_until(long target, std::chrono::milliseconds slice = std::chrono::milliseconds(20)) {
    const auto budget = std::chrono::seconds(60);  // of running time: a failure, not a wait forever
    const long max_slices = static_cast<long>(budget / slice);
    long n = -1;
    for (long i = 0; i < max_slices && frozen_; ++i) {
      ::kill(pid_, SIGCONT);
      std::this_thread::sleep_for(slice);
      ::kill(pid_, SIGSTOP);
      int status = 0;
      waitpid(pid_, &status, WUNTRACED);
      if (!WIFSTOPPED(status)) {
        frozen_ = false;
        reaped_ = true;
        exit_status_ = status;
        return -1;
      }
      n = progress_();
      if (n >= target) return n;
    }
    return n;
  }
  // Sends `signal` to the frozen child, lets it continue and returns its wait status.
  int signal_and_wait(int signal) {
    ::kill(pid_, signal);
    ::kill(pid_, SIGCONT);
    int status = 0;
    waitpid(pid_, &status, 0);
    reaped_ = true;
    frozen_ = false;
    return status;
  }
  bool frozen() const { return frozen_; }
  // How the child ended when run_until() found it gone: "exit N", "signal N" (for messages).
  std::string how_it_ended() const {
    if (!reaped_) return "still running";
    if (WIFEXITED(exit_status_)) return "exit " + std::to_string(WEXITSTATUS(exit_status_));
    if (WIFSIGNALED(exit_status_)) return "signal " + std::to_string(WTERMSIG(exit_status_));
    return "wait status " + std::to_string(exit_status_);
  }

 private:
  std::function<long()> progress_;
  pid_t pid_ = -1;
  bool frozen_ = false, reaped_ = false;
  int exit_status_ = 0;
};

}  // namespace ptsim::testing
