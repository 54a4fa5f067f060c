#include "sweep/execute.hpp"

#include <cmath>
#include <limits>

#include "sweep/runner.hpp"
#include "sweep/statistics.hpp"

namespace ptsim::sweep {

io::SweepGroupData cells_group(const Grid& grid) {
  using D = io::SweepDataset;
  using A = io::SweepAttribute;
  const std::size_t C = grid.cells();
  io::SweepGroupData g;
  auto u64 = [&](const char* name, std::uint64_t v) {
    A a;
    a.name = name, a.type = A::Type::uint64, a.u = v;
    g.attributes.push_back(a);
  };
  auto str = [&](const char* name, const std::string& v) {
    A a;
    a.name = name, a.type = A::Type::string, a.s = v;
    g.attributes.push_back(a);
  };
  auto dbl = [&](const char* name, double v) {
    A a;
    a.name = name, a.type = A::Type::float64, a.d = v;
    g.attributes.push_back(a);
  };
  u64("cells", C);
  u64("runs_per_cell", grid.runs_per_cell());
  u64("total_runs", grid.total_runs());
  u64("master_seed", grid.master_seed());
  {
    A a;
    a.name = "axes", a.type = A::Type::string_array, a.sa = grid.axis_names();
    g.attributes.push_back(a);
    A b;
    b.name = "axis_sizes", b.type = A::Type::int32_array;
    for (auto k : grid.axis_sizes()) b.ia.push_back(static_cast<int>(k));
    g.attributes.push_back(b);
  }
  const auto& d = grid.spec().initial_state;
  str("direction", d.direction == DirectionKind::sphere ? "sphere" : "list");
  str("norm", d.norm == DirectionNorm::euclidean ? "euclidean" : "PT");
  str("magnitude", d.magnitude == MagnitudeKind::fixed ? "fixed" : "log_uniform");
  dbl("magnitude_min", d.magnitude_min);
  dbl("magnitude_max", d.magnitude_max);

  std::vector<CellParameters> p;
  for (std::size_t c = 0; c < C; ++c) p.push_back(grid.parameters(c));
  auto strings = [&](const char* name, auto get) {
    D ds;
    ds.name = name, ds.type = D::Type::string, ds.rows = C;
    for (const auto& x : p) ds.strings.push_back(get(x));
    g.datasets.push_back(std::move(ds));
  };
  auto doubles = [&](const char* name, auto get) {
    D ds;
    ds.name = name, ds.rows = C;
    for (const auto& x : p) ds.doubles.push_back(get(x));
    g.datasets.push_back(std::move(ds));
  };
  strings("controller", [](const CellParameters& x) { return x.controller; });
  strings("sampling_scheme",
          [](const CellParameters& x) { return std::string(simulation::to_string(x.sampling_scheme)); });
  doubles("T", [](const CellParameters& x) { return x.T; });
  doubles("sampling_period", [](const CellParameters& x) { return x.sampling_period; });
  doubles("tau", [](const CellParameters& x) { return x.tau; });
  doubles("noise_amplitude", [](const CellParameters& x) { return x.noise_amplitude; });
  doubles("disturbance_amplitude", [](const CellParameters& x) { return x.disturbance_amplitude; });
  doubles("disturbance_frequency", [](const CellParameters& x) { return x.disturbance_frequency; });
  D design;
  design.name = "design", design.type = D::Type::int64, design.rows = C;
  for (const auto& x : p) design.ints.push_back(static_cast<std::int64_t>(x.design));
  g.datasets.push_back(std::move(design));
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

std::vector<CellStatistics> finish_statistics(io::SweepFile& file, const Grid& grid) {
  CellStatisticsAccumulator table(grid.cells(), file.path());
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

SweepOutcome execute_sweep(const Grid& grid, const SweepJob& job) {
  SweepOutcome out;
  out.total = grid.total_runs();
  io::SweepFile file = [&] {
    if (!job.resume) return io::SweepFile::create(job.output, sweep_file_header(grid, job.metadata, job.chunk_size));
    io::SweepFile f = io::SweepFile::open(job.output, true);
    if (f.scenario_attribute("yaml") != job.metadata.scenario_text)
      throw ResumeMismatch(job.output + ": --resume: the file was written for a different scenario "
                           "text than " + job.metadata.scenario_path +
                           " (resume needs the scenario file unchanged)");
    return f;
  }();
  std::vector<IndexRange> todo{{0, out.total}};
  // The statistics follow the table as it is written (the rows already there first, in the
  // file's order), so the end of the sweep does not read the table back: bitwise the same as
  // finish_statistics(file, grid), which tests check.
  CellStatisticsAccumulator statistics(grid.cells(), file.path());
  if (job.resume) {
    todo = runs_to_do(file, out.total, &out.present_before);
    statistics.add_table(file);
    file.record_resume(job.metadata.created_utc, job.metadata.command_line);
  }
  const auto units = make_units(todo, job.chunk_size);
  RunnerOptions options;
  options.threads = job.threads;
  options.stop = job.stop;
  if (job.progress)
    options.progress = [&](std::uint64_t done) { job.progress(out.present_before, done, out.total); };
  const RunnerReport report =
      run_units(grid, units, options, [&](const std::vector<io::SweepRow>& rows) {
        file.append_rows(rows);
        for (const auto& r : rows)
          statistics.add({r.index, r.cell, r.status, r.settling_time, r.final_residual});
      });
  out.written = report.runs_written;
  out.interrupted = report.interrupted;
  out.present = file.rows();
  out.complete = out.present == out.total;
  out.statistics = finish_statistics(file, grid, statistics);
  for (const auto& s : out.statistics) out.failed += static_cast<std::uint64_t>(s.failed);
  file.close();
  return out;
}

}  // namespace ptsim::sweep
