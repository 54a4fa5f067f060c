#pragma once
// Progress of a sweep on stderr: on a terminal a single line redrawn with '\r' (at most 10 times
// a second)
//     [##########..........]  50.0%  5000/10000 runs  612 runs/s  ETA 0:00:08
// and otherwise (a log file, a pipe) a plain line every `interval` seconds
//     ptsim sweep: 5000/10000 runs (50.0%), 612 runs/s, ETA 0:00:08
// The rate counts the runs done in this session (a resumed sweep's earlier runs are in `done`
// from the start but not in the rate). quiet: prints nothing.

#include <chrono>
#include <cstdint>
#include <cstdio>

namespace ptsim::sweep {

class Progress {
 public:
  Progress(std::uint64_t total, std::uint64_t already_done, bool quiet, double interval_seconds = 10,
           std::FILE* out = stderr);
  // runs_this_session: runs completed since the start of this session.
  void update(std::uint64_t runs_this_session);
  // Final line (terminal: ends the redrawn line with a newline).
  void finish(std::uint64_t runs_this_session);

 private:
  void print(std::uint64_t runs, bool final);
  using Clock = std::chrono::steady_clock;
  std::uint64_t total_, already_;
  bool quiet_, tty_;
  double interval_;
  std::FILE* out_;
  Clock::time_point start_, last_;
};

}  // namespace ptsim::sweep
