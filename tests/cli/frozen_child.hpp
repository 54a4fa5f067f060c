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
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <iterator>
#include <sstream>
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
  // Sends `signal` to the frozen child, lets it continue and returns its wait status; with
  // `cpu_seconds`, the CPU time (user + system) the child had used when it ended.
  int signal_and_wait(int signal, double* cpu_seconds = nullptr) {
    ::kill(pid_, signal);
    ::kill(pid_, SIGCONT);
    int status = 0;
    struct rusage usage {};
    wait4(pid_, &status, 0, &usage);
    reaped_ = true;
    frozen_ = false;
    if (cpu_seconds)
      *cpu_seconds = static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
                     1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
    return status;
  }
  // The CPU time (user + system, seconds) the child has used so far (/proc/<pid>/stat); -1 if
  // unreadable. Measures work independently of the machine's load (the wall clock does not).
  double cpu_seconds() const {
    std::ifstream in("/proc/" + std::to_string(pid_) + "/stat");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto close = text.rfind(')');  // the command name may hold spaces
    if (close == std::string::npos) return -1;
    std::istringstream fields(text.substr(close + 2));
    std::string field;
    long utime = -1, stime = -1;
    for (int k = 3; k <= 15 && fields >> field; ++k) {  // fields 14, 15: utime, stime
      if (k == 14) utime = std::stol(field);
      if (k == 15) stime = std::stol(field);
    }
    if (utime < 0 || stime < 0) return -1;
    return static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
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
