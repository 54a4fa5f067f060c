#pragma once
// A whole sweep into a sweep file (io/sweep_file.hpp): creates the file (or, with resume, opens
// it, checks that it holds the same scenario text and finds the runs already present), runs
// exactly the missing runs (runner.hpp; MPI ranks: mpi_runner.hpp), appends them chunk by chunk,
// and (re)writes /cells/statistics at the end -- also when interrupted. The statistics follow
// the table as it is written (CellStatisticsAccumulator: the rows a resumed file already holds
// first, then each chunk appended), the same path with threads and with MPI ranks.

#include <cstdint>
#include <functional>
#include <future>
#include <string>

#include "io/run_file.hpp"
#include "io/sweep_file.hpp"
#include "sweep/grid.hpp"
#include "sweep/runner.hpp"
#include "sweep/statistics.hpp"

namespace ptsim::sweep {

struct SweepJob {
  std::string output;
  bool resume = false;
  std::uint64_t chunk_size = 256;      // runs per chunk (per write and flush, per HDF5 chunk)
  unsigned threads = 1;
  io::RunFileMetadata metadata;        // scenario text etc.; on resume: command line, time
  std::function<bool()> stop;          // polled: SIGINT/SIGTERM seen
  // Progress: called with (runs present before this session, runs done this session, total,
  // the work estimate of the ETA).
  std::function<void(std::uint64_t, std::uint64_t, std::uint64_t, const WorkEstimate&)> progress;
};

struct SweepOutcome {
  std::uint64_t total = 0;          // runs of the sweep
  std::uint64_t present_before = 0; // rows found by --resume (0 for a new file)
  std::uint64_t written = 0;        // rows written in this session
  std::uint64_t present = 0;        // rows in the file at the end
  std::uint64_t failed = 0;         // failed runs in the whole file (solver_failure, event_limit)
  bool interrupted = false;
  bool complete = false;            // every run is in the file
  std::vector<CellStatistics> statistics;  // of every row in the file, per cell
};

// The resumed file was written for another scenario text (a math::InputError: bad input).
class ResumeMismatch : public math::InputError {
 public:
  using math::InputError::InputError;
};

// The /cells group of a grid (sweep_file.hpp) and the file header.
io::SweepGroupData cells_group(const Grid& grid);
io::SweepFileHeader sweep_file_header(const Grid& grid, const io::RunFileMetadata& metadata,
                                      std::uint64_t chunk_size);

// The file of a job, created or (resume) opened and checked, and what is left to do. A new file
// is created on a thread of its own while the first runs are computed (all runs are to do, the
// file is not needed before the first write): creating it takes 13-19 ms (HDF5's /scenario,
// /designs, /cells, the empty /runs; 2026-12-24), time in which the other MPI ranks, or the
// other core, would otherwise wait. run_opened_sweep takes it once created (its writer's loop
// looks every poll; the first write waits for it) and rethrows the creation's error then.
struct OpenedSweep {
  std::future<io::SweepFile> file;
  std::vector<IndexRange> todo;     // the missing runs
  std::uint64_t present_before = 0; // rows already in the file
};
// Starts creating job.output, or with job.resume opens it, checks its scenario text, finds the
// missing runs and records the resume. Throws ResumeMismatch, math::InputError (not a sweep file,
// duplicate rows), std::runtime_error (HDF5); the creation's errors (std::runtime_error, HDF5)
// come with the file.
OpenedSweep open_or_resume(const Grid& grid, const SweepJob& job);
// Runs the opened sweep's missing runs (this process's threads and, if not null, `remote`),
// appends them, writes the statistics and closes the file.
SweepOutcome run_opened_sweep(const Grid& grid, const SweepJob& job, OpenedSweep opened,
                              RemoteWorkers* remote = nullptr);

// open_or_resume + run_opened_sweep (threads only).
SweepOutcome execute_sweep(const Grid& grid, const SweepJob& job);

// The runs still to do in an existing file (sorted disjoint ranges); throws if the file has
// duplicate or out-of-range indices. present receives the number of rows.
std::vector<IndexRange> runs_to_do(const io::SweepFile& file, std::uint64_t total,
                                          std::uint64_t* present);

// T of each cell (the CellStatisticsAccumulator's prescribed_times).
std::vector<double> cell_prescribed_times(const Grid& grid);
// Recomputes and writes /cells/statistics from every row of the file; returns them.
std::vector<CellStatistics> finish_statistics(io::SweepFile& file, const Grid& grid);
// Writes /cells/statistics from an accumulator that holds every row of the file; returns them.
std::vector<CellStatistics> finish_statistics(io::SweepFile& file, const Grid& grid,
                                              CellStatisticsAccumulator& table);

}  // namespace ptsim::sweep
