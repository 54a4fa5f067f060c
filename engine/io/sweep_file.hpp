#pragma once
// The HDF5 sweep file: a Monte Carlo sweep's scenario, designs, grid cells, one table row per run
// (written in chunks as the sweep goes) and per-cell statistics (written at the end).
//
// Layout (format_version 3). Conventions as in run_file.hpp / hdf5_file.hpp: shapes (rows, cols)
// row-major, little-endian doubles and integers, variable-length UTF-8 strings; n = rows of A,
// E = the number of output.epsilons, C = the number of cells, Q = 7 quantile levels, H = bins.
//
//   /                    root; attributes: format = "ptsim sweep file", format_version (int32) = 3
//   /scenario            group; attributes (strings) as in the run file: yaml (the scenario text,
//                        verbatim: `--resume` and `ptsim replay` rebuild the sweep from it), path,
//                        engine_version, git_revision, created_utc, command_line; after a
//                        `--resume`: resume_count (int32), resumed_utc, resume_command_line (the
//                        last resume's)
//   /plant               as in the run file: the names and units of x and u the scenario gives
//   /designs/<j>         one group per distinct prescribed time T of the sweep (j = 0, 1, ... in
//                        the order of the T axis; a single group 0 without a T axis), each with the
//                        datasets and attributes of the run file's /design
//   /cells               group; attributes: cells (uint64) = C, runs_per_cell (uint64),
//                        total_runs (uint64) = C * runs_per_cell, master_seed (uint64),
//                        axes (string array: the grid axes present, slowest-varying first),
//                        axis_sizes (int32 array), direction, norm, magnitude (strings: the x0
//                        distribution), magnitude_min, magnitude_max (doubles).
//                        Datasets of C rows, row c = cell c (grid.hpp: run i is in cell
//                        i / runs_per_cell), written at creation:
//                          controller, sampling_scheme (strings), T, sampling_period, tau,
//                          noise_amplitude, disturbance_amplitude, disturbance_frequency (doubles;
//                          NaN where the scenario has no such signal), design (int64: j of
//                          /designs/<j>), rtol, atol (doubles), method (string: adams, bdf),
//                          arrival_threshold (double): the cell's integrator settings
//   /cells/statistics    group written when the sweep ends (interrupted or not; rewritten by
//                        --resume from the whole /runs table). Attributes: complete (int32 1 iff
//                        every run of the sweep is in /runs), quantile_levels (Q doubles
//                        0.01 0.05 0.25 0.5 0.75 0.95 0.99), quantile_method (string), std_ddof
//                        (int32 0), histogram_range (string). Datasets (C rows):
//                          runs, settled, not_settled, failed (int64): rows present, by status
//                          (failed = solver_failure + event_limit);
//                          count (int64): settled runs with a finite settling time (the sample of
//                          every statistic below);
//                          mean, std, min, max (doubles, NaN if count = 0), quantiles (C x Q),
//                          histogram (C x H, int64), histogram_edges (H + 1 doubles);
//                          final_residual_quantiles (C x Q): of final_residual over the settled
//                          and not settled runs (NaN if none).
//                          The settling-time accuracy (T: the cell's prescribed time):
//                          relative_deviation_count, _max (C), _quantiles (C x Q) of |t_s - T|/T
//                          over the sample of count; relative_estimate_count, _max, _quantiles of
//                          settling_time_error_estimate / T over the settled runs with a finite
//                          estimate (count 0 when integrator.error_estimate is off);
//                          estimate_bounds (int64): runs of that sample with estimate >=
//                          |t_s - T|; deviation_histogram (C x 32, int64) of |t_s - T|/T on
//                          deviation_histogram_edges (33 doubles, 10^(-16 + k/2)),
//                          deviation_below (x < 1e-16, 0 included), deviation_above (x >= 1);
//                          attribute deviation_histogram_range (string).
//                        Definitions: sweep/statistics.hpp.
//   /runs                1-D compound dataset, one element per run, extendible, chunked
//                        (chunk_rows rows per HDF5 chunk, shuffle + deflate 1), written chunk by
//                        chunk; rows in the order written (by increasing index for a sweep never
//                        interrupted; after --resume the resumed runs follow): sort by index.
//                          index, seed, cell (uint64), x0 (n doubles), settling_time,
//                          settling_time_error_bound (the arrival extrapolation),
//                          settling_time_error_estimate (simulation/settling_error_estimate.hpp;
//                          NaN unless integrator.error_estimate is on; doubles, NaN if not
//                          settled),
//                          epsilon_settling_times (E doubles, NaN where not reached),
//                          final_residual, max_abs_u (doubles), steps, rhs_evaluations, events
//                          (int64), status (int32: 0 settled, 1 not_settled, 2 solver_failure,
//                          3 event_limit; never 4 interrupted: a run stopped by a signal is
//                          not a row, its chunk is left to --resume); packed, and the same in memory, so that a chunk is
//                          written without a type conversion (format_version 1 had a message
//                          string in each row, and converting every row was the largest part
//                          of the writing thread's work; format_version 2 had no
//                          settling_time_error_estimate)
//                        attributes: rows_written (uint64: the rows of completed chunks; rows
//                        beyond it, left by a process killed inside a write, are ignored and
//                        overwritten by --resume), messages_written (uint64: the same for
//                        /messages), epsilons (E doubles), status_codes (string), chunk_rows
//                        (uint64)
//   /messages            1-D compound dataset, extendible: index (uint64), message (string), one
//                        element per run of /runs with a non-empty message (CVODE's or the step
//                        limit's message for failed runs), appended with its chunk of /runs
//
// h5py:  r = f['runs'][:]; r[np.argsort(r['index'])]['settling_time'];
//        f['cells/statistics/quantiles'][c]; f['cells/controller'][:];
//        dict(f['messages'][:f['runs'].attrs['messages_written']]) (index -> message).
//
// Durability: create() writes the header under a temporary name and renames it to `path` when
// complete (as run_file.hpp). append_rows() writes a whole chunk and flushes, then updates
// rows_written and flushes again, so a process killed between chunks, or a write that fails (a
// full disk), leaves rows_written counting only chunks that are on disk.
// Errors: HDF5 failures throw std::runtime_error (hdf5_file.hpp); a file that is not a sweep file
// or whose shapes disagree throws math::InputError. Not thread-safe: one thread uses a SweepFile.

#include <cstdint>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "design/prescribed_time_design.hpp"
#include "io/run_file.hpp"
#include "simulation/run_result.hpp"

namespace ptsim::io {

inline constexpr int kSweepFileFormatVersion = 3;

// One row of /runs.
struct SweepRow {
  std::uint64_t index = 0, seed = 0, cell = 0;
  math::Vector x0;
  double settling_time = 0, settling_time_error_bound = 0, settling_time_error_estimate = 0;
  std::vector<double> epsilon_settling_times;
  double final_residual = 0, max_abs_u = 0;
  std::int64_t steps = 0, rhs_evaluations = 0, events = 0;
  simulation::RunStatus status = simulation::RunStatus::not_settled;
  std::string message;
};

// The packed /runs row: members in the documented order at these byte offsets, no padding; the
// same in memory, in the file (so that HDF5 writes a chunk without a type conversion: converting
// a compound member by member was the largest part of the writing thread's work, the serial part
// of a sweep) and in the MPI messages of mpi_runner.cpp. n = state size, E = epsilons.
struct RowLayout {
  std::size_t n = 0, E = 0;
  static constexpr std::size_t kIndex = 0, kSeed = 8, kCell = 16, kX0 = 24;
  std::size_t settling() const { return kX0 + 8 * n; }
  std::size_t bound() const { return settling() + 8; }
  std::size_t estimate() const { return bound() + 8; }
  std::size_t eps() const { return estimate() + 8; }
  std::size_t residual() const { return eps() + 8 * E; }
  std::size_t max_u() const { return residual() + 8; }
  std::size_t steps() const { return max_u() + 8; }
  std::size_t rhs() const { return steps() + 8; }
  std::size_t events() const { return rhs() + 8; }
  std::size_t status() const { return events() + 8; }
  std::size_t size() const { return status() + 4; }
  // Every member but the message (which lives in /messages); the row must pass check().
  void pack(const SweepRow& row, unsigned char* out) const;
  // Every member but the message; unknown status codes throw math::InputError.
  void unpack(const unsigned char* in, SweepRow& row) const;
  // Throws math::InputError (naming `file` and the run) if x0 or epsilon_settling_times has
  // the wrong size.
  void check(const SweepRow& row, const std::string& file) const;
};

// The columns of /runs the statistics need (read without the others).
struct SweepRowSummary {
  std::uint64_t index = 0, cell = 0;
  simulation::RunStatus status = simulation::RunStatus::not_settled;
  double settling_time = 0, final_residual = 0;
  double settling_time_error_estimate = 0;  // NaN unless integrator.error_estimate is on
};

// A dataset of the /cells or /cells/statistics groups: doubles (float64), int64 or strings
// (variable-length UTF-8), rows x cols (cols = 1: a 1-D dataset of shape (rows,) unless
// one_dimensional is false); values row-major, rows * cols of them.
struct SweepDataset {
  using Values = std::variant<std::vector<double>, std::vector<std::int64_t>, std::vector<std::string>>;
  std::string name;
  std::uint64_t rows = 0, cols = 1;
  Values values;
  bool one_dimensional = true;
};
// An attribute of those groups; its HDF5 type follows the value's: float64, uint64, int32,
// string, and arrays of float64, int32, strings.
struct SweepAttribute {
  using Value = std::variant<double, std::uint64_t, std::int32_t, std::string, std::vector<double>,
                             std::vector<std::int32_t>, std::vector<std::string>>;
  std::string name;
  Value value;
};
struct SweepGroupData {
  std::vector<SweepAttribute> attributes;
  std::vector<SweepDataset> datasets;
};

struct SweepFileHeader {
  RunFileMetadata metadata;
  std::vector<design::PrescribedTimeDesign> designs;  // /designs/<j>
  std::vector<double> epsilons;                       // E = size
  std::uint64_t chunk_rows = 1000;
  SweepGroupData cells;                               // /cells
};

// Bytes of one /runs row for state size n and E epsilons (the packed layout above).
std::size_t sweep_row_bytes(std::size_t n, std::size_t E);

class SweepFile {
 public:
  // Creates `path` with /scenario, /designs, /cells and an empty /runs, written under a temporary
  // name and published when complete (as RunFileWriter: see hdf5::File::create).
  static SweepFile create(const std::string& path, const SweepFileHeader& header,
                          hdf5::Existing existing = hdf5::Existing::replace);
  // Opens an existing sweep file; throws math::InputError if it is not one. writable: for
  // --resume (rows beyond rows_written are dropped).
  static SweepFile open(const std::string& path, bool writable);

  ~SweepFile();  // closes; never throws
  SweepFile(SweepFile&&) noexcept;
  SweepFile& operator=(SweepFile&&) noexcept;
  SweepFile(const SweepFile&) = delete;
  SweepFile& operator=(const SweepFile&) = delete;

  const std::string& path() const;
  std::size_t state_size() const;   // n
  std::size_t epsilon_count() const;  // E

  // Appends rows (one chunk) to /runs, updates rows_written and flushes. Throws math::InputError
  // if a row's x0 or epsilon_settling_times has the wrong size.
  void append_rows(const std::vector<SweepRow>& rows);
  std::uint64_t rows() const;  // rows_written
  // Rows [begin, begin + count) in file order.
  std::vector<SweepRow> read_rows(std::uint64_t begin, std::uint64_t count) const;
  // The index column of every row, in file order.
  std::vector<std::uint64_t> read_indices() const;
  // The summary columns of rows [begin, begin + count).
  std::vector<SweepRowSummary> read_summaries(std::uint64_t begin, std::uint64_t count) const;

  // /scenario's attribute `name` (a string).
  std::string scenario_attribute(const std::string& name) const;
  // Records a resume in /scenario (resume_count += 1, resumed_utc, resume_command_line).
  void record_resume(const std::string& utc, const std::string& command_line);
  // /cells' attribute `name` as uint64.
  std::uint64_t cells_attribute_uint64(const std::string& name) const;
  // Writes (replacing) /cells/statistics; flushes.
  void write_statistics(const SweepGroupData& statistics);

  void close();  // idempotent; throws std::runtime_error if HDF5 fails

 private:
  struct Impl;
  explicit SweepFile(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ptsim::io
