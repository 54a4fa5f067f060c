#include "sweep/runner.hpp"

#include <algorithm>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <unordered_map>

namespace ptsim::sweep {

std::vector<IndexRange> missing_ranges(std::uint64_t total, std::vector<std::uint64_t> present,
                                       std::uint64_t* duplicates) {
  std::sort(present.begin(), present.end());
  std::uint64_t dup = 0;
  std::vector<IndexRange> out;
  std::uint64_t next = 0;  // first index not yet accounted for
  for (std::size_t k = 0; k < present.size(); ++k) {
    const std::uint64_t i = present[k];
    if (i >= total)
      throw std::out_of_range("run index " + std::to_string(i) + " >= the sweep's " +
                              std::to_string(total) + " runs");
    if (k > 0 && present[k - 1] == i) {
      ++dup;
      continue;
    }
    if (i > next) out.push_back({next, i});
    next = i + 1;
  }
  if (next < total) out.push_back({next, total});
  if (duplicates) *duplicates = dup;
  return out;
}

std::vector<IndexRange> make_units(const std::vector<IndexRange>& ranges, std::uint64_t chunk) {
  if (chunk == 0) throw std::invalid_argument("make_units: chunk size 0");
  std::vector<IndexRange> out;
  for (const auto& r : ranges)
    for (std::uint64_t b = r.begin; b < r.end; b += chunk) out.push_back({b, std::min(r.end, b + chunk)});
  return out;
}

namespace {
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
}  // namespace

std::string row_difference(const io::SweepRow& a, const io::SweepRow& b) {
  if (a.index != b.index) return "index";
  if (a.seed != b.seed) return "seed";
  if (a.cell != b.cell) return "cell";
  if (a.x0.size() != b.x0.size()) return "x0";
  for (Eigen::Index i = 0; i < a.x0.size(); ++i)
    if (!same_bits(a.x0[i], b.x0[i])) return "x0";
  if (!same_bits(a.settling_time, b.settling_time)) return "settling_time";
  if (!same_bits(a.settling_time_error_bound, b.settling_time_error_bound))
    return "settling_time_error_bound";
  if (a.epsilon_settling_times.size() != b.epsilon_settling_times.size()) return "epsilon_settling_times";
  for (std::size_t i = 0; i < a.epsilon_settling_times.size(); ++i)
    if (!same_bits(a.epsilon_settling_times[i], b.epsilon_settling_times[i])) return "epsilon_settling_times";
  if (!same_bits(a.final_residual, b.final_residual)) return "final_residual";
  if (!same_bits(a.max_abs_u, b.max_abs_u)) return "max_abs_u";
  if (a.steps != b.steps) return "steps";
  if (a.rhs_evaluations != b.rhs_evaluations) return "rhs_evaluations";
  if (a.events != b.events) return "events";
  if (a.status != b.status) return "status";
  if (a.message != b.message) return "message";
  return "";
}

bool is_failure(simulation::RunStatus s) {
  return s == simulation::RunStatus::solver_failure || s == simulation::RunStatus::event_limit;
}

io::SweepRow simulate_row(const Grid& grid, simulation::RunSimulator& simulator, std::uint64_t index) {
  io::SweepRow row;
  row.index = index;
  row.seed = grid.run_seed(index);
  row.cell = grid.cell_of_run(index);
  row.x0 = grid.initial_state(index);
  simulation::RunResult r = simulator.run(row.x0, row.seed);
  simulation::clear_unreached_statistics(r);  // a failed run: NaN, not 0, for what it did not reach
  row.settling_time = r.settling_time;
  row.settling_time_error_bound = r.settling_time_error_bound;
  row.epsilon_settling_times = std::move(r.epsilon_settling_times);
  row.final_residual = r.final_residual;
  row.max_abs_u = r.max_abs_u;
  row.steps = r.steps;
  row.rhs_evaluations = r.rhs_evaluations;
  row.events = r.events;
  row.status = r.status;
  row.message = std::move(r.message);
  return row;
}

UnitPool::UnitPool(const Grid& grid, std::vector<IndexRange> units, unsigned threads,
                   std::function<bool()> stop, std::size_t window)
    : grid_(grid),
      units_(std::move(units)),
      stop_(std::move(stop)),
      window_(window ? window : 4 * std::max(1u, threads)),
      abandoned_(units_.size(), false) {
  threads = std::max(1u, threads);
  active_workers_ = threads;
  for (unsigned t = 0; t < threads; ++t) threads_.emplace_back([this] { work(); });
}

UnitPool::~UnitPool() {
  quit_ = true;
  window_cv_.notify_all();
  for (auto& t : threads_) t.join();
}

void UnitPool::work() {
  // This thread's simulators, one per cell met (units are consecutive runs, cells consecutive
  // blocks of runs: a thread meets few cells; the cache is cleared beyond kMaxCached).
  constexpr std::size_t kMaxCached = 32;
  std::unordered_map<std::size_t, std::unique_ptr<simulation::RunSimulator>> simulators;
  auto stopping = [&] { return quit_.load() || (stop_ && stop_()); };
  try {
    for (;;) {
      std::size_t k;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        while (!stopping() && !error_ && next_unit_ < units_.size() && next_unit_ >= taken_ + window_)
          window_cv_.wait_for(lock, std::chrono::milliseconds(100));
        if (stopping() || error_ || next_unit_ >= units_.size()) break;
        k = next_unit_++;
      }
      std::vector<io::SweepRow> rows;
      rows.reserve(units_[k].size());
      bool abandoned = false;
      for (std::uint64_t i = units_[k].begin; i < units_[k].end; ++i) {
        if (stopping()) {
          abandoned = true;
          break;
        }
        const std::size_t cell = grid_.cell_of_run(i);
        auto it = simulators.find(cell);
        if (it == simulators.end()) {
          if (simulators.size() >= kMaxCached) simulators.clear();
          it = simulators.emplace(cell, simulation::make_simulator(grid_.spec(cell))).first;
        }
        rows.push_back(simulate_row(grid_, *it->second, i));
        runs_completed_.fetch_add(1);
      }
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (abandoned) {
          abandoned_[k] = true;
          runs_completed_.fetch_sub(rows.size());
        } else {
          done_.emplace(k, std::move(rows));
        }
      }
      ready_cv_.notify_all();
    }
  } catch (...) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!error_) error_ = std::current_exception();
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    --active_workers_;
  }
  ready_cv_.notify_all();
}

UnitPool::Take UnitPool::take(std::size_t k, std::vector<io::SweepRow>& rows,
                              std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  auto state = [&] {
    if (error_) return Take::never;
    if (done_.count(k)) return Take::ready;
    // Never: abandoned, or not claimed and no worker will claim it any more.
    if (abandoned_[k] || (k >= next_unit_ && active_workers_ == 0)) return Take::never;
    return Take::pending;
  };
  ready_cv_.wait_for(lock, timeout, [&] { return state() != Take::pending; });
  if (error_) std::rethrow_exception(error_);
  const Take t = state();
  if (t == Take::ready) {
    auto it = done_.find(k);
    rows = std::move(it->second);
    done_.erase(it);
  }
  if (t != Take::pending) {
    taken_ = std::max(taken_, k + 1);
    window_cv_.notify_all();
  }
  return t;
}

RunnerReport run_units(const Grid& grid, const std::vector<IndexRange>& units,
                       const RunnerOptions& options,
                       const std::function<void(const std::vector<io::SweepRow>&)>& write) {
  RunnerReport report;
  UnitPool pool(grid, units, options.threads, options.stop);
  std::vector<io::SweepRow> rows;
  for (std::size_t k = 0; k < pool.units(); ++k) {
    UnitPool::Take t;
    while ((t = pool.take(k, rows, std::chrono::milliseconds(200))) == UnitPool::Take::pending)
      if (options.progress) options.progress(pool.runs_completed());
    if (t == UnitPool::Take::never) {
      report.interrupted = true;
      continue;
    }
    write(rows);
    report.runs_written += rows.size();
    for (const auto& r : rows) report.failed += is_failure(r.status) ? 1 : 0;
    if (options.progress) options.progress(pool.runs_completed());
  }
  return report;
}

}  // namespace ptsim::sweep
