#pragma once
// Running a sweep: the runs to do cut into work units of consecutive run indices, computed by a
// pool of std::threads (each owns its simulators, one per cell it meets, built from Grid::spec),
// and handed back IN UNIT ORDER to one thread (the caller: the file writer), one unit per call,
// so that the file's rows come in increasing index order. A run's row depends only on
// (scenario, run index): the same for any number of threads or MPI ranks (mpi_runner.hpp).
//
// Work units: the missing runs (all, or those --resume did not find in the file) as sorted
// disjoint ranges, cut into units of at most chunk_size consecutive indices; unit u is one chunk
// of the file (one append, one flush).
//
// Stopping (SIGINT/SIGTERM): once stop() returns true, workers claim no new unit and abandon the
// unit they are computing (its rows are not written: the file only ever holds whole units);
// completed units are still handed over. Memory is bounded: a worker does not start unit u
// before unit u - window has been taken (window = 4 x threads by default).

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "io/sweep_file.hpp"
#include "simulation/simulator.hpp"
#include "sweep/grid.hpp"

namespace ptsim::sweep {

struct IndexRange {
  std::uint64_t begin = 0, end = 0;  // [begin, end)
  std::uint64_t size() const { return end - begin; }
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

// Threads computing a list of units; take(k) hands unit k of the list back (k = 0, 1, ... in order).
class UnitPool {
 public:
  // threads >= 1. stop: polled by the workers (may be empty: never stop).
  UnitPool(const Grid& grid, std::vector<IndexRange> units, unsigned threads,
           std::function<bool()> stop, std::size_t window = 0);
  ~UnitPool();  // stops and joins the workers
  UnitPool(const UnitPool&) = delete;
  UnitPool& operator=(const UnitPool&) = delete;

  enum class Take { ready, pending, never };
  // Waits up to `timeout` for unit k; ready: rows holds its rows; never: the unit will not be
  // computed (stopped first). Rethrows a worker's exception (e.g. std::bad_alloc).
  Take take(std::size_t k, std::vector<io::SweepRow>& rows, std::chrono::milliseconds timeout);
  std::size_t units() const { return units_.size(); }
  // Runs completed so far (including runs of units not yet taken), for progress reports.
  std::uint64_t runs_completed() const { return runs_completed_.load(); }

 private:
  void work();
  const Grid& grid_;
  std::vector<IndexRange> units_;
  std::function<bool()> stop_;
  std::size_t window_;
  std::mutex mutex_;
  std::condition_variable ready_cv_, window_cv_;
  std::size_t next_unit_ = 0, taken_ = 0;  // guarded by mutex_
  std::map<std::size_t, std::vector<io::SweepRow>> done_;
  std::vector<bool> abandoned_;
  unsigned active_workers_ = 0;
  std::exception_ptr error_;
  std::atomic<bool> quit_{false};
  std::atomic<std::uint64_t> runs_completed_{0};
  std::vector<std::thread> threads_;
};

struct RunnerOptions {
  unsigned threads = 1;
  std::function<bool()> stop;  // SIGINT/SIGTERM seen
  // Called on the writer thread after each unit and at least every ~200 ms with the runs done
  // in this session (written or computed).
  std::function<void(std::uint64_t)> progress;
};
struct RunnerReport {
  std::uint64_t runs_written = 0, failed = 0;
  bool interrupted = false;  // stop() was seen and some unit was not done
};
// Runs every unit with a pool of options.threads threads and calls write(rows) for each completed
// unit in unit order on the calling thread.
RunnerReport run_units(const Grid& grid, const std::vector<IndexRange>& units,
                       const RunnerOptions& options,
                       const std::function<void(const std::vector<io::SweepRow>&)>& write);

}  // namespace ptsim::sweep
