#pragma once
// The HDF5 run file: a scenario, its design and every closed-loop run, written as runs complete.
//
// Layout (format_version 1). Shapes are (rows, cols), row-major; "K" is the number of samples,
// n = rows of A (state), m = cols of B (input); doubles are IEEE little-endian; strings are
// variable-length UTF-8; empty arrays have shape (0,).
//
//   /                    root group; attributes: format = "ptsim run file", format_version (int32) = 1
//   /scenario            group; attributes (strings): yaml (the scenario text), path,
//                        engine_version, git_revision, created_utc (ISO 8601), command_line
//   /plant               group; attributes (string arrays), each present only when the scenario
//                        gives it (plant.state_names, ...: scenarios/README.md): state_names,
//                        state_units (n strings), input_names, input_units (m strings); a unit
//                        "" means none. Readers show x_1..x_n, u_1..u_m for absent names.
//   /design              group; datasets A (n x n), B (n x m), G0 (n x n), Y0 (m x n), Gd (n x n),
//                        K0 (m x n), A0 (n x n), X (n x n), Y (m x n), K (m x n), KT (m x n),
//                        PT (n x n): each matrix M of design::PrescribedTimeDesign with M(i, j) at
//                        [i, j]. Attributes: T (double); block_sizes (int32 array); one attribute
//                        per certificate field, named as in io::certificate_to_json: the residual_*,
//                        lambda_min_*, min_real_eig_Gd, max_abs_real_eig_M and cond_* fields
//                        (doubles, also residual_symmetry_X), valid (int32, 0/1) and failures
//                        (string array, empty if valid)
//   /runs                group
//   /runs/<i>            group per run, i = 0, 1, ... (the name is the decimal run index).
//                        Datasets (only if samples were kept, i.e. K > 0):
//                          t (K), x (K x n), x_measured (K x n), u (K x m), r (K), and for a
//                          run with an input delay tau > 0 also y (K x n): the predictor
//                          y(t) = e^{A tau} x(t) + int_{t-tau}^t e^{A(t-s)} B u(s) ds the
//                          feedback acts on (eq. predictor; y(t) = x(t + tau) in the nominal
//                          loop; simulation/delayed_simulator.hpp); absent when tau = 0
//                        chunked (min(K, 4096) rows, whole rows), shuffle + deflate level 4.
//                        Row k is sample k: x[:, 0] is the first state component over time
//                        (RunResult stores x as n x K, columns = samples; the file stores its
//                        transpose). Attributes:
//                          x0 (n doubles), seed (uint64), status (string, simulation::to_string:
//                          settled, not_settled, solver_failure, event_limit, interrupted),
//                          message (string), settling_time,
//                          settling_time_error_bound (the arrival extrapolation's part),
//                          settling_time_error_estimate (the error estimate of t_s,
//                          simulation/settling_error_estimate.hpp; doubles, NaN if not settled
//                          or the estimate is off),
//                          arrival_times, exit_times, epsilons, epsilon_settling_times (double
//                          arrays, possibly empty), final_residual, max_abs_u (doubles),
//                          steps, rhs_evaluations, events, reinitializations (int64)
//   /summary             1-D compound dataset, one element per run, extendible (chunks of 256
//                        rows), rows in the order the runs were written (sort by index):
//                          index (uint64), seed (uint64), x0 (array of n doubles),
//                          settling_time, settling_time_error_estimate (doubles, NaN if not
//                          settled),
//                          status (int32: 0 settled, 1 not_settled, 2 solver_failure,
//                                  3 event_limit, 4 interrupted -- the order of
//                                  simulation::RunStatus; interrupted: the run was stopped by
//                                  SIGINT/SIGTERM at the t of its message, its samples end
//                                  there, its statistics over [0, horizon] are NaN),
//                          final_residual, max_abs_u (doubles),
//                          steps, rhs_evaluations, events (int64)
//                        attribute status_codes (string) =
//                          "0 settled, 1 not_settled, 2 solver_failure, 3 event_limit,
//                          4 interrupted" (files from before have no 4)
//
// h5py:  f = h5py.File(path);  f['runs/0/x'][:, 0];  f['summary'][:]['settling_time'];
//        f['runs/3'].attrs['status'];  f['scenario'].attrs['yaml'].
//
// Durability. The constructor writes /scenario, /design, an empty /runs and /summary under a
// temporary name, flushes and renames the file to its path (hdf5::File::create / publish);
// every write_run() writes its group and summary row and flushes (H5Fflush), so a process killed
// at any time leaves a readable file holding every completed run (not an fsync: a power loss may
// still lose the OS's buffers). While a writer has the file open, HDF5 1.10 file locking makes
// other processes' opens fail unless they set HDF5_USE_FILE_LOCKING=FALSE.
//
// Errors: HDF5 failures throw std::runtime_error naming the file, the object and the HDF5 call
// (hdf5_file.hpp); inconsistent sizes throw math::InputError ("expected N, got M"). Not
// thread-safe: a parallel sweep calls write_run() from one thread.

#include <cstdint>
#include <memory>
#include <string>

#include "design/prescribed_time_design.hpp"
#include "io/hdf5_file.hpp"
#include "plant/plant_labels.hpp"
#include "simulation/run_result.hpp"

namespace ptsim::io {

inline constexpr int kRunFileFormatVersion = 1;

struct RunFileMetadata {
  std::string scenario_text;   // the scenario YAML, verbatim
  std::string scenario_path;
  std::string engine_version;
  std::string git_revision;
  std::string created_utc;     // ISO 8601, e.g. 2024-05-01T12:00:00Z
  std::string command_line;
  plant::PlantLabels plant_labels;  // the /plant group (names and units of x and u)
};

// The code stored in /summary's status column: the position in simulation::RunStatus.
// (/runs/<i>'s status attribute is simulation::to_string(status).)
int run_status_code(simulation::RunStatus status);
// "0 settled, 1 not_settled, 2 solver_failure, 3 event_limit, 4 interrupted": the code and name
// of every status (the status_codes attribute of run files); without interrupted (a sweep file's:
// an interrupted run is never a row) "0 settled, ..., 3 event_limit".
std::string status_codes_text(bool interrupted = true);

class RunFileWriter {
 public:
  // Writes /scenario and /design, creates /runs and /summary under a temporary name and then
  // publishes the file at `path` (hdf5::File::create / publish: an existing file is replaced, with
  // Existing::replace, only by a complete header and never while another writer has it open; with
  // Existing::refuse an existing `path` is an error). n = design.A.rows(), m = design.B.cols() fix
  // the shapes of every run.
  RunFileWriter(const std::string& path, const RunFileMetadata& metadata,
                const design::PrescribedTimeDesign& design,
                hdf5::Existing existing = hdf5::Existing::replace);
  ~RunFileWriter();  // closes; never throws (errors are swallowed: call close() to see them)
  RunFileWriter(RunFileWriter&&) noexcept;
  RunFileWriter& operator=(RunFileWriter&&) noexcept;
  RunFileWriter(const RunFileWriter&) = delete;
  RunFileWriter& operator=(const RunFileWriter&) = delete;

  // Writes /runs/<index> and appends a /summary row, then flushes. Throws math::InputError if
  // x0 does not have n entries or the samples' shapes disagree (t: K, x and x_measured: n x K,
  // u: m x K, r: K, y: n x K or empty; K = 0 means no samples), std::runtime_error if /runs/<index> already exists
  // or HDF5 fails, std::logic_error after close().
  void write_run(std::size_t index, const math::Vector& x0, std::uint64_t seed,
                 const simulation::RunResult& result);

  // Flushes and closes the file (idempotent). Throws std::runtime_error if HDF5 fails.
  void close();

  const std::string& path() const;
  std::size_t runs_written() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

namespace hdf5 {
class Group;
}
// The /scenario group (attributes of `metadata`), the /plant group (metadata.plant_labels; throws
// math::InputError unless each given list has n or m entries) and a design group (/design of the
// run file; the sweep file's /designs/<j>) under `parent`, as documented above. The one writer of
// these layouts: the run file and the sweep file (sweep_file.hpp) call them.
void write_scenario_group(hdf5::Group& parent, const RunFileMetadata& metadata);
void write_plant_group(hdf5::Group& parent, const plant::PlantLabels& labels, Eigen::Index n,
                       Eigen::Index m);
void write_design_group(hdf5::Group& parent, const std::string& name,
                        const design::PrescribedTimeDesign& design);

}  // namespace ptsim::io
