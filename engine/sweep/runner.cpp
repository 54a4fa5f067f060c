#include "sweep/runner.hpp"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <unordered_map>
#include <utility>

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
  if (!same_bits(a.settling_time_error_estimate, b.settling_time_error_estimate))
    return "settling_time_error_estimate";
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
  row.settling_time_error_estimate = r.settling_time_error_estimate;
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

// ---- RunDispenser ------------------------------------------------------------------------------

RunDispenser::RunDispenser(std::vector<IndexRange> units, std::size_t window)
    : units_(std::move(units)), window_(std::max<std::size_t>(1, window)) {
  while (unit_ < units_.size() && units_[unit_].empty()) ++unit_;
}

IndexRange RunDispenser::next(std::uint64_t max_runs, std::size_t units_written) {
  if (exhausted() || unit_ >= units_written + window_) return {};
  const IndexRange& u = units_[unit_];
  const std::uint64_t begin = u.begin + next_run_;
  const std::uint64_t end = std::min(u.end, begin + std::max<std::uint64_t>(1, max_runs));
  next_run_ += end - begin;
  if (u.begin + next_run_ >= u.end) {
    next_run_ = 0;
    do ++unit_;
    while (unit_ < units_.size() && units_[unit_].empty());
  }
  return {begin, end};
}

// ---- RunPool -----------------------------------------------------------------------------------

double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

RunPool::RunPool(const Grid& grid, unsigned threads, std::function<bool()> stop)
    : grid_(grid), stop_(std::move(stop)) {
  threads = std::max(1u, threads);
  active_workers_ = threads;
  for (unsigned t = 0; t < threads; ++t) threads_.emplace_back([this] { work(); });
}

RunPool::~RunPool() {
  quit_ = true;
  feed_cv_.notify_all();
  for (auto& t : threads_) t.join();
}

void RunPool::feed(IndexRange runs) {
  if (runs.empty()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    queue_.push_back(runs);
    queued_ += runs.size();
  }
  feed_cv_.notify_all();
}

void RunPool::close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  feed_cv_.notify_all();
}

std::uint64_t RunPool::queued() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queued_;
}

bool RunPool::wake_condition() const {
  return error_ || done_.size() >= wake_rows_ || signal_;
}

void RunPool::work() {
  // This thread's simulators, one per cell met (runs are taken in index order and cells are
  // consecutive blocks of runs: a thread meets few cells; the cache is cleared beyond kMaxCached).
  constexpr std::size_t kMaxCached = 32;
  std::unordered_map<std::size_t, std::unique_ptr<simulation::RunSimulator>> simulators;
  auto stopping = [&] { return quit_.load() || (stop_ && stop_()); };
  try {
    for (;;) {
      std::uint64_t i;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        // The stop is polled while waiting for runs too (at most this late).
        constexpr std::chrono::milliseconds kStopPoll{100};
        if (queue_.empty() && !closed_) {  // idle: the writer may have rows to write and runs to feed
          signal_ = true;
          done_cv_.notify_all();
        }
        while (!stopping() && !error_ && queue_.empty() && !closed_) feed_cv_.wait_for(lock, kStopPoll);
        if (stopping() || error_ || queue_.empty()) break;
        IndexRange& front = queue_.front();
        i = front.begin++;
        if (front.empty()) queue_.pop_front();
        --queued_;
        if (queued_ + 1 == low_water_) {  // just fell below the low-water mark: feed me
          signal_ = true;
          done_cv_.notify_all();
        }
      }
      const double t0 = thread_cpu_seconds();
      const std::size_t cell = grid_.cell_of_run(i);
      auto it = simulators.find(cell);
      if (it == simulators.end()) {
        if (simulators.size() >= kMaxCached) simulators.clear();
        it = simulators.emplace(cell, simulation::make_simulator(grid_.spec(cell))).first;
        // A run in progress ends within ~1 ms of the stop (simulator.hpp, kStopPollSubsteps).
        it->second->set_stop(stopping);
      }
      ComputedRun run{simulate_row(grid_, *it->second, i), 0.0};
      run.seconds = thread_cpu_seconds() - t0;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (run.row.status == simulation::RunStatus::interrupted) {
          // Not a result: its unit stays incomplete (not written; --resume recomputes it).
          ++interrupted_;
          break;
        }
        done_.push_back(std::move(run));
        if (done_.size() >= wake_rows_) done_cv_.notify_all();
      }
    }
  } catch (...) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!error_) error_ = std::current_exception();
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    --active_workers_;
    signal_ = true;
  }
  done_cv_.notify_all();
  feed_cv_.notify_all();
}

void RunPool::drain(std::vector<ComputedRun>& out, std::size_t wake_rows, std::uint64_t low_water,
                    std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  wake_rows_ = std::max<std::size_t>(1, wake_rows);
  low_water_ = low_water;
  done_cv_.wait_for(lock, timeout, [&] { return wake_condition(); });
  signal_ = false;
  if (error_) std::rethrow_exception(error_);
  for (auto& r : done_) out.push_back(std::move(r));
  done_.clear();
}

bool RunPool::finished() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return active_workers_ == 0 && done_.empty();
}

std::uint64_t RunPool::dropped() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queued_ + interrupted_;
}

// ---- ChunkAssembler ----------------------------------------------------------------------------

ChunkAssembler::ChunkAssembler(std::vector<IndexRange> units) : units_(std::move(units)) {}

std::size_t ChunkAssembler::unit_of(std::uint64_t index) const {
  // The last unit beginning at or before index (units are sorted and disjoint).
  auto it = std::upper_bound(units_.begin(), units_.end(), index,
                             [](std::uint64_t i, const IndexRange& u) { return i < u.begin; });
  if (it == units_.begin() || index >= std::prev(it)->end)
    throw std::logic_error("sweep runner: run " + std::to_string(index) + " is in no unit");
  return static_cast<std::size_t>(std::prev(it) - units_.begin());
}

void ChunkAssembler::add(io::SweepRow row) {
  const std::size_t u = unit_of(row.index);
  if (u < next_) throw std::logic_error("sweep runner: run " + std::to_string(row.index) + " of a unit already written");
  Slot& slot = open_[u];
  if (slot.rows.empty()) {
    slot.rows.resize(units_[u].size());
    slot.present.assign(units_[u].size(), false);
  }
  const std::size_t k = static_cast<std::size_t>(row.index - units_[u].begin);
  if (slot.present[k]) throw std::logic_error("sweep runner: run " + std::to_string(row.index) + " given twice");
  slot.rows[k] = std::move(row);
  slot.present[k] = true;
  ++slot.filled;
}

bool ChunkAssembler::pop_next(std::vector<io::SweepRow>& rows) {
  if (next_ >= units_.size()) return false;
  auto it = open_.find(next_);
  if (it == open_.end() || it->second.filled < units_[next_].size()) return false;
  rows = std::move(it->second.rows);
  open_.erase(it);
  ++next_;
  return true;
}

void ChunkAssembler::skip_next() {
  if (next_ >= units_.size()) return;
  open_.erase(next_);
  ++next_;
}

// ---- RunsAhead ---------------------------------------------------------------------------------

std::uint64_t RunsAhead::runs() const {
  constexpr std::uint64_t kMost = kBlocksAheadPerThread * kRunsPerBlock;
  std::uint64_t per_thread = kMost;
  if (runs_ > 0 && seconds_ > 0) {
    const double mean = seconds_ / static_cast<double>(runs_);
    per_thread = static_cast<std::uint64_t>(
        std::clamp(std::ceil(kRefillSeconds / mean), 1.0, static_cast<double>(kMost)));
  }
  return per_thread * threads_;
}

// ---- run_units ---------------------------------------------------------------------------------

namespace {
// The runs of each cell in the units (for the work estimate).
std::vector<std::uint64_t> runs_per_cell(const Grid& grid, const std::vector<IndexRange>& units) {
  std::vector<std::uint64_t> out(grid.cells(), 0);
  const std::uint64_t per = grid.runs_per_cell();
  for (const auto& u : units)
    for (std::uint64_t b = u.begin; b < u.end;) {
      const std::size_t c = grid.cell_of_run(b);
      const std::uint64_t e = std::min(u.end, (c + 1) * per);
      out[c] += e - b;
      b = e;
    }
  return out;
}
}  // namespace

RunnerReport run_units(const Grid& grid, const std::vector<IndexRange>& units,
                       const RunnerOptions& options,
                       const std::function<void(const std::vector<io::SweepRow>&)>& write,
                       RemoteWorkers* remote) {
  // Units ahead of the first unwritten one whose runs may be handed out: enough for every
  // thread to be busy while an earlier slow run holds its unit back, few enough that the rows
  // waiting for it stay a few chunks.
  constexpr std::size_t kWindowUnitsPerThread = 4;
  // The writer's longest sleep without MPI (progress lines, the stop flag).
  constexpr std::chrono::milliseconds kWriterPoll{50};
  const unsigned threads = std::max(1u, options.threads);
  RunnerReport report;
  RunPool pool(grid, threads, options.stop);
  ChunkAssembler chunks(units);
  RunDispenser dispenser(units, kWindowUnitsPerThread * threads * (remote ? 2 : 1));
  WorkEstimate work(runs_per_cell(grid, units));
  // Alone, this process's threads may take every run the window allows (they still take them
  // one by one); with other ranks it keeps only a few blocks per thread, so that no rank holds
  // runs the others could be computing.
  const std::uint64_t unit_runs = units.empty() ? 1 : units.front().size();
  RunsAhead runs_ahead(threads);
  const std::uint64_t block = remote ? kRunsPerBlock : unit_runs;
  const std::size_t wake_rows = static_cast<std::size_t>(remote ? threads * kRunsPerBlock : unit_runs);
  std::uint64_t completed = 0;
  std::vector<ComputedRun> done;
  std::vector<io::SweepRow> rows;
  auto deliver = [&](ComputedRun run) {
    work.record(run.row.cell, run.seconds);
    ++completed;
    chunks.add(std::move(run.row));
  };
  bool closed = false;
  for (;;) {
    if (options.stop && options.stop()) dispenser.stop();
    const std::uint64_t ahead = remote ? runs_ahead.runs() : UINT64_MAX;
    const std::uint64_t low_water = remote ? (ahead + 1) / 2 : unit_runs * threads;
    for (std::uint64_t q = pool.queued(); q < ahead;) {
      const IndexRange r = dispenser.next(std::min(block, ahead - q), chunks.next());
      if (r.empty()) break;
      pool.feed(r);
      q += r.size();
    }
    if (!closed && dispenser.exhausted()) {
      pool.close();
      closed = true;
    }
    done.clear();
    pool.drain(done, wake_rows, low_water, remote ? kRemotePollInterval : kWriterPoll);
    for (auto& d : done) {
      runs_ahead.record(d.seconds);
      deliver(std::move(d));
    }
    if (remote) remote->poll(dispenser, chunks.next(), deliver);
    while (chunks.pop_next(rows)) {
      write(rows);
      report.runs_written += rows.size();
      for (const auto& r : rows) report.failed += is_failure(r.status) ? 1 : 0;
    }
    if (options.progress) options.progress(completed, work);
    if (pool.finished() && (!remote || remote->finished())) break;
    // A run lost by a stopped rank keeps its unit from completing: stop handing out runs
    // beyond it too (the sweep is interrupted either way).
    if (remote && remote->lost() > 0) dispenser.stop();
  }
  // Interrupted: the units left incomplete are skipped, the complete ones after them written.
  while (chunks.next() < chunks.units()) {
    if (chunks.pop_next(rows)) {
      write(rows);
      report.runs_written += rows.size();
      for (const auto& r : rows) report.failed += is_failure(r.status) ? 1 : 0;
    } else {
      report.interrupted = true;
      chunks.skip_next();
    }
  }
  return report;
}

}  // namespace ptsim::sweep
