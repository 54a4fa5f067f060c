#pragma once
// Progress of a sweep on stderr: on a terminal a single line redrawn with '\r' (at most 10 times
// a second)
//     [##########..........]  50.0%  5000/10000 runs  612 runs/s  ETA 0:00:08
// and otherwise (a log file, a pipe) a plain line every `interval` seconds
//     ptsim sweep: 5000/10000 runs (50.0%), 612 runs/s, ETA 0:00:08
// The rate counts the runs done in this session (a resumed sweep's earlier runs are in `done`
// from the start but not in the rate). quiet: prints nothing.
//
// The ETA is by WORK, not by runs: run costs differ by orders of magnitude between cells (a
// noisy continuous-time cell costs ~1000x a sampled one), so "remaining runs / run rate" is
// wrong whenever the expensive cells come late. WorkEstimate measures the work of each completed
// run (its thread's CPU seconds) and estimates the remaining work cell by cell:
//     W_rem = sum_c  m_c * w_c,   w_c = (work done in cell c) / (runs done in cell c),
// m_c the runs of cell c still to do; w_c of a cell with no run done yet is the mean over every
// run done. ETA = W_rem / (work done / elapsed): the work done per wall-clock second counts every
// thread and rank.

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <vector>

namespace ptsim::sweep {

class WorkEstimate {
 public:
  WorkEstimate() = default;
  // to_do[c]: the runs of cell c this session has to do.
  explicit WorkEstimate(std::vector<std::uint64_t> to_do);
  // A run of `cell` completed with `work` (seconds).
  void record(std::size_t cell, double work);
  double done() const { return done_work_; }  // work of the runs recorded
  std::uint64_t runs() const { return done_runs_; }
  double remaining() const;                   // W_rem above (0 once every run is recorded)

 private:
  std::vector<std::uint64_t> to_do_, runs_;
  std::vector<double> work_;
  double done_work_ = 0;
  std::uint64_t done_runs_ = 0;
};

// Seconds left: remaining / (done / elapsed); NaN before any work is done (unknown).
double eta_seconds(double elapsed, const WorkEstimate& work);

class Progress {
 public:
  Progress(std::uint64_t total, std::uint64_t already_done, bool quiet, double interval_seconds = 10,
           std::FILE* out = stderr);
  // runs_this_session: runs completed since the start of this session; work: their estimate.
  void update(std::uint64_t runs_this_session, const WorkEstimate& work);
  // Final line (terminal: ends the redrawn line with a newline).
  void finish(std::uint64_t runs_this_session);

 private:
  void print(std::uint64_t runs, const WorkEstimate* work, bool final);
  using Clock = std::chrono::steady_clock;
  std::uint64_t total_, already_;
  bool quiet_, tty_;
  double interval_;
  std::FILE* out_;
  Clock::time_point start_, last_;
};

}  // namespace ptsim::sweep
