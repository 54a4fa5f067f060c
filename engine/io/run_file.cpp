#include "io/run_file.hpp"

#include <stdexcept>
#include <utility>
#include <vector>

#include "io/design_report.hpp"
#include "io/hdf5_file.hpp"

namespace ptsim::io {

using simulation::RunStatus;

// The codes documented in run_file.hpp (and stored in /summary's status_codes attribute).
static_assert(static_cast<int>(RunStatus::settled) == 0 &&
                  static_cast<int>(RunStatus::not_settled) == 1 &&
                  static_cast<int>(RunStatus::solver_failure) == 2 &&
                  static_cast<int>(RunStatus::event_limit) == 3 &&
                  static_cast<int>(RunStatus::interrupted) == 4,
              "RunStatus changed: update the status codes of run_file.hpp");

int run_status_code(RunStatus status) { return static_cast<int>(status); }

std::string status_codes_text(bool interrupted) {
  std::string text;
  for (RunStatus s : {RunStatus::settled, RunStatus::not_settled, RunStatus::solver_failure,
                      RunStatus::event_limit, RunStatus::interrupted}) {
    if (s == RunStatus::interrupted && !interrupted) continue;
    if (!text.empty()) text += ", ";
    text += std::to_string(run_status_code(s)) + " " + simulation::to_string(s);
  }
  return text;
}

void write_scenario_group(hdf5::Group& root, const RunFileMetadata& meta) {
  hdf5::Group g = root.create_group("scenario");
  g.set_attribute("yaml", meta.scenario_text);
  g.set_attribute("path", meta.scenario_path);
  g.set_attribute("engine_version", meta.engine_version);
  g.set_attribute("git_revision", meta.git_revision);
  g.set_attribute("created_utc", meta.created_utc);
  g.set_attribute("command_line", meta.command_line);
  g.close();
}

void write_plant_group(hdf5::Group& root, const plant::PlantLabels& labels, Eigen::Index n,
                       Eigen::Index m) {
  hdf5::Group g = root.create_group("plant");
  auto write = [&](const char* name, const std::vector<std::string>& list, Eigen::Index size) {
    if (list.empty()) return;  // not given
    if (static_cast<Eigen::Index>(list.size()) != size)
      throw math::InputError(std::string("plant labels: ") + name + ": expected " +
                             std::to_string(size) + " entries, got " + std::to_string(list.size()));
    g.set_attribute(name, list);
  };
  write("state_names", labels.state_names, n);
  write("state_units", labels.state_units, n);
  write("input_names", labels.input_names, m);
  write("input_units", labels.input_units, m);
  g.close();
}

void write_design_group(hdf5::Group& root, const std::string& name,
                        const design::PrescribedTimeDesign& d) {
  hdf5::Group g = root.create_group(name);
  const std::pair<const char*, const math::Matrix*> matrices[] = {
      {"A", &d.A},   {"B", &d.B},   {"G0", &d.G0}, {"Y0", &d.Y0}, {"Gd", &d.Gd}, {"K0", &d.K0},
      {"A0", &d.A0}, {"X", &d.X},   {"Y", &d.Y},   {"K", &d.K},   {"KT", &d.KT}, {"PT", &d.PT},
  };
  for (const auto& [name, M] : matrices) g.write_matrix(name, *M);
  g.set_attribute("T", d.T);
  g.set_attribute("block_sizes", d.block_sizes);
  // The certificate's fields under the names of certificate_to_json (the JSON report and the file
  // agree by construction): numbers as doubles, valid as 0/1, failures as a string array.
  const nlohmann::json cert = certificate_to_json(d.certificate);
  for (const auto& [key, value] : cert.items()) {
    if (value.is_boolean()) {
      g.set_attribute(key, value.get<bool>() ? 1 : 0);
    } else if (value.is_number()) {
      g.set_attribute(key, value.get<double>());
    } else if (value.is_array()) {
      g.set_attribute(key, value.get<std::vector<std::string>>());
    } else {
      throw std::logic_error("run file: certificate field '" + key + "' has an unexpected type");
    }
  }
  // certificate_to_json does not (yet) report this field; the file keeps every field.
  if (!cert.contains("residual_symmetry_X"))
    g.set_attribute("residual_symmetry_X", d.certificate.residual_symmetry_X);
  if (!d.xi.empty()) {  // the exported pair in the simulator's coordinates, x = Phi xi
    hdf5::Group xi = g.create_group("xi");
    const std::pair<const char*, math::Matrix> xi_matrices[] = {
        {"Phi", d.xi.Phi}, {"Phi_inv", d.xi.Phi_inv}, {"lambda", d.xi.lambda},
        {"A0", d.xi.A0},   {"B", d.xi.B},             {"K0", d.xi.K0},
        {"KT", d.xi.KT},   {"PT", d.xi.PT},           {"XT", d.xi.XT},
    };
    for (const auto& [name, M] : xi_matrices) xi.write_matrix(name, M);
    xi.close();
  }
  g.close();
}

namespace {

std::vector<hdf5::Column> summary_columns(std::size_t n) {
  using hdf5::ColumnType;
  return {
      {"index", ColumnType::uint64},         {"seed", ColumnType::uint64},
      {"x0", ColumnType::float64, n},        {"settling_time", ColumnType::float64},
      {"settling_time_error_estimate", ColumnType::float64},
      {"status", ColumnType::int32},         {"final_residual", ColumnType::float64},
      {"max_abs_u", ColumnType::float64},    {"steps", ColumnType::int64},
      {"rhs_evaluations", ColumnType::int64}, {"events", ColumnType::int64},
  };
}

hdf5::File create_file(const std::string& path, const RunFileMetadata& meta,
                       const design::PrescribedTimeDesign& d, hdf5::Existing existing) {
  const Eigen::Index n = d.A.rows();
  if (n < 1) throw math::InputError("run file " + path + ": design.A is empty");
  math::require_shape(d.A, n, n, "run file " + path + ": design.A");
  math::require_shape(d.B, n, -1, "run file " + path + ": design.B");
  hdf5::File f = hdf5::File::create(path, existing);
  f.set_attribute("format", "ptsim run file");
  f.set_attribute("format_version", kRunFileFormatVersion);
  write_scenario_group(f, meta);
  write_plant_group(f, meta.plant_labels, n, d.B.cols());
  write_design_group(f, "design", d);
  return f;
}

// Samples of K columns: an empty matrix is accepted for K = 0 (keep_samples = false).
void require_samples(const math::Matrix& M, Eigen::Index rows, Eigen::Index K,
                     const std::string& name) {
  if (K == 0 && M.size() == 0) return;
  math::require_shape(M, rows, K, name);
}

void require_size(const math::Vector& v, Eigen::Index size, const std::string& name) {
  if (v.size() != size)
    throw math::InputError(name + ": expected " + std::to_string(size) + " entries, got " +
                           std::to_string(v.size()));
}

}  // namespace

struct RunFileWriter::Impl {
  Impl(const std::string& p, const RunFileMetadata& meta, const design::PrescribedTimeDesign& d,
       hdf5::Existing existing)
      : path(p),
        n(d.A.rows()),
        m(d.B.cols()),
        file(create_file(p, meta, d, existing)),
        runs(file.create_group("runs")),
        summary(file.create_table("summary", summary_columns(static_cast<std::size_t>(n)))) {
    summary.set_attribute("status_codes", status_codes_text());
    file.publish();  // flushes: from here on `path` is a valid run file
  }

  std::string path;
  Eigen::Index n, m;
  // Declared in opening order: destroyed (closed) in reverse, the file last.
  hdf5::File file;
  hdf5::Group runs;
  hdf5::Table summary;
  std::size_t written = 0;
};

RunFileWriter::RunFileWriter(const std::string& path, const RunFileMetadata& metadata,
                             const design::PrescribedTimeDesign& design, hdf5::Existing existing)
    : impl_(std::make_unique<Impl>(path, metadata, design, existing)) {}

RunFileWriter::~RunFileWriter() {
  try {
    close();
  } catch (...) {
    // A destructor must not throw; close() reports the error to callers who ask.
  }
}

RunFileWriter::RunFileWriter(RunFileWriter&&) noexcept = default;
RunFileWriter& RunFileWriter::operator=(RunFileWriter&&) noexcept = default;

void RunFileWriter::write_run(std::size_t index, const math::Vector& x0, std::uint64_t seed,
                              const simulation::RunResult& r) {
  if (!impl_ || !impl_->file.is_open())
    throw std::logic_error("RunFileWriter::write_run after close()");
  Impl& s = *impl_;
  const std::string name = std::to_string(index);
  const std::string where = "run file " + s.path + ", run " + name;
  require_size(x0, s.n, where + ": x0");
  const Eigen::Index K = r.t.size();
  require_samples(r.x, s.n, K, where + ": x");
  require_samples(r.x_measured, s.n, K, where + ": x_measured");
  require_samples(r.u, s.m, K, where + ": u");
  require_size(r.r, K, where + ": r");
  require_samples(r.y, s.n, r.y.size() == 0 ? 0 : K, where + ": y");

  hdf5::Group g = s.runs.create_group(name);  // throws if this run was written before
  if (K > 0) {
    const auto rows = static_cast<hsize_t>(K);
    g.write_vector("t", r.t);
    // Eigen stores an n x K matrix column by column, i.e. exactly the K x n matrix (one row per
    // sample) row by row: the transpose costs nothing.
    g.write_rows("x", r.x.data(), rows, static_cast<hsize_t>(s.n));
    g.write_rows("x_measured", r.x_measured.data(), rows, static_cast<hsize_t>(s.n));
    g.write_rows("u", r.u.data(), rows, static_cast<hsize_t>(s.m));
    g.write_vector("r", r.r);
    // The predictor's samples of an input-delay run (empty when tau = 0: no dataset).
    if (r.y.size() != 0) g.write_rows("y", r.y.data(), rows, static_cast<hsize_t>(s.n));
  }
  g.set_attribute("x0", x0);
  g.set_attribute("seed", seed);
  g.set_attribute("status", simulation::to_string(r.status));
  g.set_attribute("message", r.message);
  g.set_attribute("settling_time", r.settling_time);
  g.set_attribute("settling_time_error_bound", r.settling_time_error_bound);
  g.set_attribute("settling_time_error_estimate", r.settling_time_error_estimate);
  g.set_attribute("arrival_times", r.arrival_times);
  g.set_attribute("exit_times", r.exit_times);
  g.set_attribute("epsilons", r.epsilons);
  g.set_attribute("epsilon_settling_times", r.epsilon_settling_times);
  g.set_attribute("final_residual", r.final_residual);
  g.set_attribute("max_abs_u", r.max_abs_u);
  g.set_attribute("steps", static_cast<std::int64_t>(r.steps));
  g.set_attribute("rhs_evaluations", static_cast<std::int64_t>(r.rhs_evaluations));
  g.set_attribute("events", static_cast<std::int64_t>(r.events));
  g.set_attribute("reinitializations", static_cast<std::int64_t>(r.reinitializations));
  g.close();

  hdf5::Table::Row row = s.summary.make_row();
  row.set_uint64("index", index)
      .set_uint64("seed", seed)
      .set_doubles("x0", x0)
      .set_double("settling_time", r.settling_time)
      .set_double("settling_time_error_estimate", r.settling_time_error_estimate)
      .set_int32("status", run_status_code(r.status))
      .set_double("final_residual", r.final_residual)
      .set_double("max_abs_u", r.max_abs_u)
      .set_int64("steps", r.steps)
      .set_int64("rhs_evaluations", r.rhs_evaluations)
      .set_int64("events", r.events);
  s.summary.append(row);
  // A killed process keeps every run that got this far.
  s.file.flush();
  ++s.written;
}

void RunFileWriter::close() {
  if (!impl_ || !impl_->file.is_open()) return;
  impl_->summary.close();
  impl_->runs.close();
  impl_->file.close();  // H5Fclose writes everything still buffered
}

const std::string& RunFileWriter::path() const {
  if (!impl_) throw std::logic_error("RunFileWriter: moved-from");
  return impl_->path;
}

std::size_t RunFileWriter::runs_written() const { return impl_ ? impl_->written : 0; }

}  // namespace ptsim::io
