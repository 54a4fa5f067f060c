#include "sweep/execute.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <optional>

#include "sweep/runner.hpp"
#include "sweep/statistics.hpp"

namespace ptsim::sweep {

io::SweepGroupData cells_group(const Grid& grid) {
  const std::size_t C = grid.cells();
  io::SweepGroupData g;
  auto attribute = [&](const char* name, io::SweepAttribute::Value v) { g.attributes.push_back({name, std::move(v)}); };
  attribute("cells", std::uint64_t{C});
  attribute("runs_per_cell", std::uint64_t{grid.runs_per_cell()});
  attribute("total_runs", std::uint64_t{grid.total_runs()});
  attribute("master_seed", std::uint64_t{grid.master_seed()});
  attribute("axes", grid.axis_names());
  {
    std::vector<std::int32_t> sizes;
    for (auto k : grid.axis_sizes()) sizes.push_back(static_cast<std::int32_t>(k));
    attribute("axis_sizes", std::move(sizes));
  }
  const auto& d = grid.spec().initial_state;
  attribute("direction", std::string(to_string(d.direction)));
  attribute("norm", std::string(to_string(d.norm)));
  attribute("magnitude", std::string(to_string(d.magnitude)));
  attribute("magnitude_min", double{d.magnitude_min});
  attribute("magnitude_max", double{d.magnitude_max});

  std::vector<CellParameters> p;
  for (std::size_t c = 0; c < C; ++c) p.push_back(grid.parameters(c));
  auto column = [&](const char* name, auto get) {
    std::vector<decltype(get(p.front()))> v;
    for (const auto& x : p) v.push_back(get(x));
    g.datasets.push_back({name, C, 1, std::move(v), true});
  };
  column("controller", [](const CellParameters& x) { return x.controller; });
  column("sampling_scheme",
         [](const CellParameters& x) { return std::string(simulation::to_string(x.sampling_scheme)); });
  column("T", [](const CellParameters& x) { return x.T; });
  column("sampling_period", [](const CellParameters& x) { return x.sampling_period; });
  column("tau", [](const CellParameters& x) { return x.tau; });
  column("noise_amplitude", [](const CellParameters& x) { return x.noise_amplitude; });
  column("disturbance_amplitude", [](const CellParameters& x) { return x.disturbance_amplitude; });
  column("disturbance_frequency", [](const CellParameters& x) { return x.disturbance_frequency; });
  column("design", [](const CellParameters& x) { return static_cast<std::int64_t>(x.design); });
  column("rtol", [](const CellParameters& x) { return x.rtol; });
  column("atol", [](const CellParameters& x) { return x.atol; });
  column("method", [](const CellParameters& x) {
    return std::string(simulation::to_string(x.method));
  });
  column("arrival_threshold", [](const CellParameters& x) { return x.arrival_threshold; });
  return g;
}

io::SweepFileHeader sweep_file_header(const Grid& grid, const io::RunFileMetadata& metadata,
                                      std::uint64_t chunk_size) {
  io::SweepFileHeader h;
  h.metadata = metadata;
  h.designs = grid.designs();
  h.epsilons = grid.scenario().output.epsilons;
  h.chunk_rows = chunk_size;
  h.cells = cells_group(grid);
  return h;
}

std::vector<IndexRange> runs_to_do(const io::SweepFile& file, std::uint64_t total,
                                   std::uint64_t* present) {
  std::vector<std::uint64_t> indices = file.read_indices();
  if (present) *present = indices.size();
  std::uint64_t duplicates = 0;
  std::vector<IndexRange> todo;
  try {
    todo = missing_ranges(total, std::move(indices), &duplicates);
  } catch (const std::out_of_range& e) {
    throw math::InputError(file.path() + ": /runs: " + e.what());
  }
  if (duplicates > 0)
    throw math::InputError(file.path() + ": /runs holds " + std::to_string(duplicates) +
                           " duplicate run indices (not written by ptsim sweep)");
  return todo;
}

std::vector<double> cell_prescribed_times(const Grid& grid) {
  std::vector<double> T;
  for (std::size_t c = 0; c < grid.cells(); ++c) T.push_back(grid.parameters(c).T);
  return T;
}

std::vector<CellStatistics> finish_statistics(io::SweepFile& file, const Grid& grid) {
  CellStatisticsAccumulator table(cell_prescribed_times(grid), file.path());
  table.add_table(file);
  return finish_statistics(file, grid, table);
}

std::vector<CellStatistics> finish_statistics(io::SweepFile& file, const Grid& grid,
                                              CellStatisticsAccumulator& table) {
  const int bins = grid.spec().histogram_bins;
  const double horizon = grid.scenario().horizon;
  const auto stats = table.finish(horizon, bins);
  std::uint64_t rows = 0;
  for (const auto& s : stats) rows += static_cast<std::uint64_t>(s.runs);
  file.write_statistics(statistics_group(stats, horizon, bins, rows == grid.total_runs()));
  return stats;
}

OpenedSweep open_or_resume(const Grid& grid, const SweepJob& job) {
  const std::uint64_t total = grid.total_runs();
  if (!job.resume)
    return {std::async(std::launch::async,
                       [&grid, &job] {
                         return io::SweepFile::create(job.output,
                                                      sweep_file_header(grid, job.metadata, job.chunk_size));
                       }),
            {{0, total}}, 0};
  io::SweepFile f = io::SweepFile::open(job.output, true);
  if (f.scenario_attribute("yaml") != job.metadata.scenario_text)
    throw ResumeMismatch(job.output + ": --resume: the file was written for a different scenario "
                         "text than " + job.metadata.scenario_path +
                         " (resume needs the scenario file unchanged)");
  std::uint64_t present = 0;
  auto todo = runs_to_do(f, total, &present);
  f.record_resume(job.metadata.created_utc, job.metadata.command_line);
  std::promise<io::SweepFile> opened;
  opened.set_value(std::move(f));
  return {opened.get_future(), std::move(todo), present};
}

SweepOutcome run_opened_sweep(const Grid& grid, const SweepJob& job, OpenedSweep opened,
                              RemoteWorkers* remote) {
  SweepOutcome out;
  out.total = grid.total_runs();
  out.present_before = opened.present_before;
  // The file once created or opened (open_or_resume); only this thread calls HDF5 after that.
  std::optional<io::SweepFile> opened_file;
  auto file = [&]() -> io::SweepFile& {
    if (!opened_file) opened_file.emplace(opened.file.get());
    return *opened_file;
  };
  // The statistics follow the table as it is written (the rows already there first, in the
  // file's order), so the end of the sweep does not read the table back: bitwise the same as
  // finish_statistics(file, grid), which tests check.
  CellStatisticsAccumulator statistics(cell_prescribed_times(grid), job.output);
  if (out.present_before > 0) statistics.add_table(file());
  RunnerOptions options;
  options.threads = job.threads;
  options.stop = job.stop;
  // The writer's loop also takes the file as soon as it is created, so that a failed creation
  // stops the sweep within a poll of the writer, not at the first chunk (the whole sweep, when it
  // is smaller than a chunk).
  options.progress = [&](std::uint64_t done, const WorkEstimate& work) {
    if (!opened_file && opened.file.wait_for(std::chrono::seconds(0)) == std::future_status::ready) file();
    if (job.progress) job.progress(out.present_before, done, out.total, work);
  };
  const RunnerReport report = run_units(
      grid, make_units(opened.todo, job.chunk_size), options,
      [&](const std::vector<io::SweepRow>& rows) {
        file().append_rows(rows);
        for (const auto& r : rows)
          statistics.add({r.index, r.cell, r.status, r.settling_time, r.final_residual,
                          r.settling_time_error_estimate});
      },
      remote);
  out.written = report.runs_written;
  out.interrupted = report.interrupted;
  out.present = file().rows();
  out.complete = out.present == out.total;
  out.statistics = finish_statistics(file(), grid, statistics);
  for (const auto& s : out.statistics) out.failed += static_cast<std::uint64_t>(s.failed);
  file().close();
  return out;
}

SweepOutcome execute_sweep(const Grid& grid, const SweepJob& job) {
  return run_opened_sweep(grid, job, open_or_resume(grid, job));
}

}  // namespace ptsim::sweep
