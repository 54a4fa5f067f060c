#include "sweep/progress.hpp"

#include <unistd.h>

#include <cmath>
#include <string>

namespace ptsim::sweep {
namespace {
std::string hms(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--:--";
  const auto s = static_cast<long long>(seconds + 0.5);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%lld:%02lld:%02lld", s / 3600, (s / 60) % 60, s % 60);
  return buf;
}
}  // namespace

WorkEstimate::WorkEstimate(std::vector<std::uint64_t> to_do)
    : to_do_(std::move(to_do)), runs_(to_do_.size(), 0), work_(to_do_.size(), 0.0) {}

void WorkEstimate::record(std::size_t cell, double work) {
  if (cell >= to_do_.size()) return;  // not a cell of this session (not expected)
  ++runs_[cell];
  work_[cell] += work;
  ++done_runs_;
  done_work_ += work;
}

double WorkEstimate::remaining() const {
  if (done_runs_ == 0) return NAN;
  const double mean = done_work_ / static_cast<double>(done_runs_);
  double w = 0;
  for (std::size_t c = 0; c < to_do_.size(); ++c) {
    if (runs_[c] >= to_do_[c]) continue;
    const double per_run = runs_[c] > 0 ? work_[c] / static_cast<double>(runs_[c]) : mean;
    w += static_cast<double>(to_do_[c] - runs_[c]) * per_run;
  }
  return w;
}

double eta_seconds(double elapsed, const WorkEstimate& work) {
  const double remaining = work.remaining();
  if (remaining == 0) return 0;
  if (!(work.done() > 0) || !(elapsed > 0)) return NAN;
  return remaining * elapsed / work.done();
}

Progress::Progress(std::uint64_t total, std::uint64_t already_done, bool quiet,
                   double interval_seconds, std::FILE* out)
    : total_(total),
      already_(already_done),
      quiet_(quiet),
      tty_(::isatty(::fileno(out)) == 1),
      interval_(interval_seconds),
      out_(out),
      start_(Clock::now()),
      last_(start_) {}

void Progress::update(std::uint64_t runs, const WorkEstimate& work) {
  if (quiet_) return;
  const auto now = Clock::now();
  const double since = std::chrono::duration<double>(now - last_).count();
  if (since < (tty_ ? 0.1 : interval_)) return;
  last_ = now;
  print(runs, &work, false);
}

void Progress::finish(std::uint64_t runs) {
  if (quiet_) return;
  print(runs, nullptr, true);
}

void Progress::print(std::uint64_t runs, const WorkEstimate* work, bool final) {
  const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
  const std::uint64_t done = already_ + runs;
  const double rate = elapsed > 0 ? static_cast<double>(runs) / elapsed : 0.0;
  const double eta = final || done >= total_ ? 0.0 : work ? eta_seconds(elapsed, *work) : NAN;
  const double percent = total_ ? 100.0 * static_cast<double>(done) / static_cast<double>(total_) : 100.0;
  if (tty_) {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(percent / 100.0 * kWidth);
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.resize(kWidth, '.');
    std::fprintf(out_, "\r[%s] %5.1f%%  %llu/%llu runs  %.0f runs/s  ETA %s   ", bar.c_str(), percent,
                 static_cast<unsigned long long>(done), static_cast<unsigned long long>(total_),
                 rate, hms(eta).c_str());
    if (final) std::fprintf(out_, "\n");
  } else {
    std::fprintf(out_, "ptsim sweep: %llu/%llu runs (%.1f%%), %.0f runs/s, %s %s\n",
                 static_cast<unsigned long long>(done), static_cast<unsigned long long>(total_),
                 percent, rate, final ? "elapsed" : "ETA", hms(final ? elapsed : eta).c_str());
  }
  std::fflush(out_);
}

}  // namespace ptsim::sweep
