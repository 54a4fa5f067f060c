#pragma once
// Running a sweep: the runs to do are shared PER RUN between a pool of std::threads (and, under
// MPI, the other ranks: mpi_runner.hpp), and written IN INDEX ORDER, in chunks, by one thread
// (the caller of run_units). A run's row depends only on (scenario, run index): the file is
// bitwise the same for any number of threads or MPI ranks, and for any scheduling.
//
// Units: the missing runs (all, or those --resume did not find in the file) as sorted disjoint
// ranges, cut into units of at most chunk_size consecutive indices; unit u is one chunk of the
// file (one append, one flush). Units are the unit of WRITING only: computing is shared run by
// run, so a sweep with fewer runs than threads x chunk_size, or with a few expensive runs, still
// keeps every thread busy (a thread that finishes a cheap run takes the next run, whichever
// unit it is in).
//
//   RunDispenser   hands out the runs in index order, in blocks of at most the caller's size,
//                  never beyond `window` units ahead of the first unit not yet written (memory
//                  bound: the rows waiting for an earlier, slower run of their unit);
//   RunPool        threads taking fed runs ONE AT A TIME (each owns its simulators, one per cell
//                  it meets, built from Grid::spec) and collecting their rows;
//   ChunkAssembler puts the rows (in any order) back into their units and hands the units out
//                  in unit order once complete.
//
// Stopping (SIGINT/SIGTERM): once stop() returns true, no thread starts a new run and the runs
// in progress end within ~1 ms (RunSimulator::set_stop) with status interrupted; such a run is
// not a result and is dropped, so its unit stays incomplete; units left incomplete are not
// written (the file only ever holds whole units), complete ones are, in unit order.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "io/sweep_file.hpp"
#include "simulation/simulator.hpp"
#include "sweep/grid.hpp"
#include "sweep/progress.hpp"

namespace ptsim::sweep {

struct IndexRange {
  std::uint64_t begin = 0, end = 0;  // [begin, end)
  std::uint64_t size() const { return end - begin; }
  bool empty() const { return end <= begin; }
};

// The runs of [0, total) not in `present`, as sorted disjoint ranges. duplicates (if not null)
// receives the number of indices present more than once; throws std::out_of_range for an index
// >= total.
std::vector<IndexRange> missing_ranges(std::uint64_t total, std::vector<std::uint64_t> present,
                                       std::uint64_t* duplicates = nullptr);
// The ranges cut into units of at most chunk_size (>= 1) runs (a unit never spans two ranges).
std::vector<IndexRange> make_units(const std::vector<IndexRange>& ranges, std::uint64_t chunk_size);

// One run of the sweep: its seed, x0 and result as a table row (the simulator must be built from
// grid.spec(grid.cell_of_run(index))).
io::SweepRow simulate_row(const Grid& grid, simulation::RunSimulator& simulator, std::uint64_t index);
// "" if the rows are bitwise identical (every field, doubles compared by their bits), else the
// name of the first field that differs.
std::string row_difference(const io::SweepRow& a, const io::SweepRow& b);
// A failed run: status solver_failure or event_limit.
bool is_failure(simulation::RunStatus status);

// A computed run: its row and the CPU seconds its thread spent on it (the work measure of the
// progress estimate, unaffected by other processes on the cores; not part of the file).
struct ComputedRun {
  io::SweepRow row;
  double seconds = 0;
};

// The runs of a list of units in index order, in blocks of consecutive runs within one unit.
class RunDispenser {
 public:
  // window >= 1: runs of unit u are handed out only while u < units_written + window.
  RunDispenser(std::vector<IndexRange> units, std::size_t window);
  // The next at most max_runs (>= 1) runs; empty if none may be handed out now (window) or ever.
  IndexRange next(std::uint64_t max_runs, std::size_t units_written);
  // Nothing more will be handed out: every run was, or stop() was called.
  bool exhausted() const { return stopped_ || unit_ >= units_.size(); }
  void stop() { stopped_ = true; }

 private:
  std::vector<IndexRange> units_;
  std::size_t window_, unit_ = 0;
  std::uint64_t next_run_ = 0;  // within units_[unit_]
  bool stopped_ = false;
};

// The CPU time of the calling thread (CLOCK_THREAD_CPUTIME_ID), seconds.
double thread_cpu_seconds();

// Threads computing the runs fed to them, one run at a time, in the order fed.
class RunPool {
 public:
  // threads >= 1. stop: polled by the workers before each run and by their simulators during
  // it (may be empty: never stop).
  RunPool(const Grid& grid, unsigned threads, std::function<bool()> stop);
  ~RunPool();  // stops and joins the workers
  RunPool(const RunPool&) = delete;
  RunPool& operator=(const RunPool&) = delete;

  void feed(IndexRange runs);
  // No more runs will be fed: the workers end once the queue is empty.
  void close();
  // Runs fed and not yet started.
  std::uint64_t queued() const;
  // Waits up to `timeout` until at least wake_rows rows are done, or since the last drain the
  // queue fell below low_water runs, a worker found it empty or a worker ended; then moves the
  // rows done so far to the end of `out`.
  // Rethrows a worker's exception (e.g. std::bad_alloc).
  void drain(std::vector<ComputedRun>& out, std::size_t wake_rows, std::uint64_t low_water,
             std::chrono::milliseconds timeout);
  // Every worker has ended (closed and empty, or stopped) and every row was drained.
  bool finished() const;
  // Runs fed that no worker will start or finish (stopped; interrupted runs are dropped): known
  // once finished().
  std::uint64_t dropped() const;

 private:
  void work();
  bool wake_condition() const;  // mutex_ held
  const Grid& grid_;
  std::function<bool()> stop_;
  mutable std::mutex mutex_;
  std::condition_variable feed_cv_, done_cv_;
  std::deque<IndexRange> queue_;  // guarded by mutex_
  std::uint64_t queued_ = 0;      // runs in queue_
  std::uint64_t interrupted_ = 0;  // runs stopped in progress (dropped)
  std::vector<ComputedRun> done_;
  std::size_t wake_rows_ = 1;
  std::uint64_t low_water_ = 0;
  bool closed_ = false;
  bool signal_ = false;  // a worker asked the writer to wake (low water, idle, ended)
  unsigned active_workers_ = 0;
  std::exception_ptr error_;
  std::atomic<bool> quit_{false};
  std::vector<std::thread> threads_;
};

// The rows of a list of units, gathered in any order and handed out unit by unit in unit order.
class ChunkAssembler {
 public:
  explicit ChunkAssembler(std::vector<IndexRange> units);
  // Throws std::logic_error for a run in no unit or given twice.
  void add(io::SweepRow row);
  // The next unit if complete (rows in index order); false otherwise.
  bool pop_next(std::vector<io::SweepRow>& rows);
  // Skips the next unit (it will never be complete: interrupted).
  void skip_next();
  std::size_t next() const { return next_; }  // units handed out or skipped so far
  std::size_t units() const { return units_.size(); }

 private:
  struct Slot {
    std::vector<io::SweepRow> rows;
    std::vector<bool> present;
    std::uint64_t filled = 0;
  };
  std::size_t unit_of(std::uint64_t index) const;
  std::vector<IndexRange> units_;
  std::map<std::size_t, Slot> open_;
  std::size_t next_ = 0;
};

// Other processes computing runs of this sweep (the other MPI ranks, mpi_runner.cpp), served by
// run_units on the calling thread between its own work.
class RemoteWorkers {
 public:
  virtual ~RemoteWorkers() = default;
  // Answers their requests for runs from the dispenser (units_written: the window), passes each
  // run they completed to `deliver`; returns without blocking.
  virtual void poll(RunDispenser& dispenser, std::size_t units_written,
                    const std::function<void(ComputedRun)>& deliver) = 0;
  // Every remote worker has ended; lost: runs handed to them and never returned (stopped).
  virtual bool finished() const = 0;
  virtual std::uint64_t lost() const = 0;
};

struct RunnerOptions {
  unsigned threads = 1;
  std::function<bool()> stop;  // SIGINT/SIGTERM seen
  // Called on the writer thread at least every ~50 ms with the runs completed in this session
  // (written or waiting for their unit) and the work estimate.
  std::function<void(std::uint64_t, const WorkEstimate&)> progress;
};
struct RunnerReport {
  std::uint64_t runs_written = 0, failed = 0;
  bool interrupted = false;  // some unit was not written (stopped)
};
// Computes every run of the units (this process's pool of options.threads threads and, if not
// null, `remote`) and calls write(rows) for each complete unit in unit order on the calling
// thread.
RunnerReport run_units(const Grid& grid, const std::vector<IndexRange>& units,
                       const RunnerOptions& options,
                       const std::function<void(const std::vector<io::SweepRow>&)>& write,
                       RemoteWorkers* remote = nullptr);

// Runs handed to this process's own pool at a time when other ranks share the work (a rank that
// has taken many runs would leave the others idle at the end), and the poll interval of the MPI
// messages on the writer thread.
inline constexpr std::uint64_t kRunsPerBlock = 4;
inline constexpr std::uint64_t kBlocksAheadPerThread = 2;
inline constexpr std::chrono::milliseconds kRemotePollInterval{1};

// How many runs a process keeps queued for its threads (fed or asked for) when other ranks share
// the work: kRefillSeconds of work per thread by the mean CPU cost of the runs it has computed,
// so that more arrive before the queue runs dry (a request takes a poll interval on each side,
// and rank 0's writer may be compressing a chunk), from 1 to kBlocksAheadPerThread blocks per
// thread (before the first run: the most). Fewer queued runs leave less for one rank alone at the
// end: with 8 queued runs of ~7 ms each rank 0 worked 55-60 ms alone at the end of 400 uneven
// runs (BM_SweepMpiTwoRanks), a run of ~11 ms (the smoke study) now queues 1 per thread.
class RunsAhead {
 public:
  explicit RunsAhead(unsigned threads) : threads_(std::max(1u, threads)) {}
  void record(double cpu_seconds) {
    ++runs_;
    seconds_ += cpu_seconds;
  }
  std::uint64_t runs() const;

 private:
  static constexpr double kRefillSeconds = 0.005;
  unsigned threads_;
  std::uint64_t runs_ = 0;
  double seconds_ = 0;
};

}  // namespace ptsim::sweep
