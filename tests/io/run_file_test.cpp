// Tests of the HDF5 run file (io/run_file.hpp). The file is written through RunFileWriter and read
// back independently: with the raw HDF5 C API here (no code shared with the writer except the
// handle closer), with h5dump, and with h5py, the reader most users will have.
//
// Tolerances: none. Every value written is a double, an integer or a string and HDF5 stores them
// bit for bit (IEEE little-endian on a little-endian machine, deflate is lossless), so every
// comparison is exact (NaN compared as NaN).
#include "io/run_file.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "io/design_report.hpp"
#include "io/hdf5_file.hpp"

namespace {

using ptsim::io::RunFileMetadata;
using ptsim::io::RunFileWriter;
using ptsim::io::hdf5::Handle;
using ptsim::math::Matrix;
using ptsim::math::Vector;
using ptsim::simulation::RunResult;
using ptsim::simulation::RunStatus;
using ::testing::HasSubstr;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr Eigen::Index kN = 2, kM = 1, kK = 7;  // state, input, samples of run 0
constexpr std::uint64_t kSeed0 = 0xFEDCBA9876543210ull;  // > 2^63: exercises unsigned storage
constexpr std::uint64_t kSeed1 = 42;

// ---- raw C API readers (ok() throws on a failed open/read, which fails the test) ----

hid_t ok(hid_t id, const char* what) {
  if (id < 0) throw std::runtime_error(std::string("test reader: ") + what + " failed");
  return id;
}

struct Reader {
  Handle file;
  explicit Reader(const std::string& path)
      : file(ok(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), "H5Fopen"), H5Fclose) {}

  bool exists(const std::string& path) const {
    return H5Lexists(file.get(), path.c_str(), H5P_DEFAULT) > 0;
  }
  Handle attribute(const std::string& object, const std::string& name) const {
    return Handle(ok(H5Aopen_by_name(file.get(), object.c_str(), name.c_str(), H5P_DEFAULT,
                                     H5P_DEFAULT),
                     ("H5Aopen_by_name " + object + " " + name).c_str()),
                  H5Aclose);
  }
  // Number of elements and rank of an attribute's dataspace (rank -1: scalar).
  std::pair<hssize_t, int> attribute_extent(const std::string& object, const std::string& name) const {
    Handle a = attribute(object, name);
    Handle s(ok(H5Aget_space(a.get()), "H5Aget_space"), H5Sclose);
    const bool scalar = H5Sget_simple_extent_type(s.get()) == H5S_SCALAR;
    return {H5Sget_simple_extent_npoints(s.get()), scalar ? -1 : H5Sget_simple_extent_ndims(s.get())};
  }
  template <class T>
  std::vector<T> attribute_values(const std::string& object, const std::string& name,
                                  hid_t mem_type) const {
    Handle a = attribute(object, name);
    Handle s(ok(H5Aget_space(a.get()), "H5Aget_space"), H5Sclose);
    std::vector<T> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(s.get())));
    if (!v.empty()) ok(H5Aread(a.get(), mem_type, v.data()), "H5Aread");
    return v;
  }
  double attr_double(const std::string& o, const std::string& n) const {
    auto v = attribute_values<double>(o, n, H5T_NATIVE_DOUBLE);
    return v.at(0);
  }
  std::vector<double> attr_doubles(const std::string& o, const std::string& n) const {
    return attribute_values<double>(o, n, H5T_NATIVE_DOUBLE);
  }
  std::int64_t attr_int64(const std::string& o, const std::string& n) const {
    return attribute_values<std::int64_t>(o, n, H5T_NATIVE_INT64).at(0);
  }
  std::uint64_t attr_uint64(const std::string& o, const std::string& n) const {
    return attribute_values<std::uint64_t>(o, n, H5T_NATIVE_UINT64).at(0);
  }
  // Variable-length strings (scalar: one element).
  std::vector<std::string> attr_strings(const std::string& o, const std::string& n) const {
    Handle a = attribute(o, n);
    Handle ftype(ok(H5Aget_type(a.get()), "H5Aget_type"), H5Tclose);
    if (H5Tis_variable_str(ftype.get()) <= 0) throw std::runtime_error(n + " is not a vlen string");
    Handle s(ok(H5Aget_space(a.get()), "H5Aget_space"), H5Sclose);
    std::vector<char*> p(static_cast<std::size_t>(H5Sget_simple_extent_npoints(s.get())), nullptr);
    std::vector<std::string> out;
    if (p.empty()) return out;
    Handle mtype(ok(H5Tcopy(H5T_C_S1), "H5Tcopy"), H5Tclose);
    H5Tset_size(mtype.get(), H5T_VARIABLE);
    H5Tset_cset(mtype.get(), H5T_CSET_UTF8);
    ok(H5Aread(a.get(), mtype.get(), p.data()), "H5Aread");
    for (char* c : p) out.emplace_back(c ? c : "");
    H5Dvlen_reclaim(mtype.get(), s.get(), H5P_DEFAULT, p.data());
    return out;
  }
  std::string attr_string(const std::string& o, const std::string& n) const {
    return attr_strings(o, n).at(0);
  }

  // A dataset of doubles: its shape and its elements in row-major order.
  struct Array {
    std::vector<hsize_t> shape;
    std::vector<double> data;
    double at(hsize_t i, hsize_t j) const { return data.at(i * shape.at(1) + j); }
  };
  Array dataset(const std::string& path) const {
    Handle d(ok(H5Dopen2(file.get(), path.c_str(), H5P_DEFAULT), ("H5Dopen2 " + path).c_str()),
             H5Dclose);
    Handle s(ok(H5Dget_space(d.get()), "H5Dget_space"), H5Sclose);
    Array a;
    a.shape.resize(static_cast<std::size_t>(H5Sget_simple_extent_ndims(s.get())));
    H5Sget_simple_extent_dims(s.get(), a.shape.data(), nullptr);
    a.data.resize(static_cast<std::size_t>(H5Sget_simple_extent_npoints(s.get())));
    if (!a.data.empty())
      ok(H5Dread(d.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, a.data.data()), "H5Dread");
    return a;
  }
  // Chunk dims and whether deflate (level) and shuffle are in the dataset's pipeline.
  struct Storage {
    std::vector<hsize_t> chunk;
    int deflate_level = -1;
    bool shuffle = false;
  };
  Storage storage(const std::string& path) const {
    Handle d(ok(H5Dopen2(file.get(), path.c_str(), H5P_DEFAULT), "H5Dopen2"), H5Dclose);
    Handle p(ok(H5Dget_create_plist(d.get()), "H5Dget_create_plist"), H5Pclose);
    Storage st;
    if (H5Pget_layout(p.get()) == H5D_CHUNKED) {
      st.chunk.resize(2);
      st.chunk.resize(static_cast<std::size_t>(H5Pget_chunk(p.get(), 2, st.chunk.data())));
    }
    for (int i = 0; i < H5Pget_nfilters(p.get()); ++i) {
      unsigned flags = 0, values[4] = {0, 0, 0, 0};
      std::size_t nvalues = 4;
      const H5Z_filter_t f =
          H5Pget_filter2(p.get(), static_cast<unsigned>(i), &flags, &nvalues, values, 0, nullptr, nullptr);
      if (f == H5Z_FILTER_DEFLATE) st.deflate_level = static_cast<int>(values[0]);
      if (f == H5Z_FILTER_SHUFFLE) st.shuffle = true;
    }
    return st;
  }
  hsize_t links_in(const std::string& group) const {
    H5G_info_t info;
    ok(H5Gget_info_by_name(file.get(), group.c_str(), &info, H5P_DEFAULT), "H5Gget_info_by_name");
    return info.nlinks;
  }

  // One column of the /summary compound table, read through a one-member memory type (HDF5
  // converts by member name), so the test does not depend on the writer's packing.
  template <class T>
  std::vector<T> column(const std::string& name, hid_t member_type, std::size_t per_row = 1) const {
    Handle d(ok(H5Dopen2(file.get(), "/summary", H5P_DEFAULT), "H5Dopen2 /summary"), H5Dclose);
    Handle s(ok(H5Dget_space(d.get()), "H5Dget_space"), H5Sclose);
    const auto rows = static_cast<std::size_t>(H5Sget_simple_extent_npoints(s.get()));
    Handle member(per_row == 1 ? ok(H5Tcopy(member_type), "H5Tcopy")
                               : ok(H5Tarray_create2(member_type, 1, std::vector<hsize_t>{per_row}.data()),
                                    "H5Tarray_create2"),
                  H5Tclose);
    Handle t(ok(H5Tcreate(H5T_COMPOUND, sizeof(T) * per_row), "H5Tcreate"), H5Tclose);
    ok(H5Tinsert(t.get(), name.c_str(), 0, member.get()), "H5Tinsert");
    std::vector<T> v(rows * per_row);
    if (rows > 0) ok(H5Dread(d.get(), t.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "H5Dread");
    return v;
  }
  hsize_t summary_rows() const {
    Handle d(ok(H5Dopen2(file.get(), "/summary", H5P_DEFAULT), "H5Dopen2 /summary"), H5Dclose);
    Handle s(ok(H5Dget_space(d.get()), "H5Dget_space"), H5Sclose);
    return static_cast<hsize_t>(H5Sget_simple_extent_npoints(s.get()));
  }
};

bool same(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

// ---- fixtures ----

Matrix filled(Eigen::Index rows, Eigen::Index cols, double base) {
  Matrix M(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index j = 0; j < cols; ++j) M(i, j) = base + 10.0 * static_cast<double>(i) + static_cast<double>(j);
  return M;
}

// A design filled by hand (double integrator with made-up gains): only the storage is tested.
ptsim::design::PrescribedTimeDesign fake_design() {
  ptsim::design::PrescribedTimeDesign d;
  d.A = (Matrix(2, 2) << 0, 1, 0, 0).finished();
  d.B = (Matrix(2, 1) << 0, 1).finished();
  d.T = 1.5;
  d.G0 = filled(kN, kN, 0.125);
  d.Y0 = filled(kM, kN, 1.25);
  d.Gd = (Matrix(2, 2) << 2, 0, 0, 1).finished();
  d.K0 = filled(kM, kN, -3.5);
  d.A0 = filled(kN, kN, 4.75);
  d.X = (Matrix(2, 2) << 2, -0.5, -0.5, 1).finished();
  d.Y = filled(kM, kN, 5.5);
  d.K = filled(kM, kN, -6.25);
  d.KT = filled(kM, kN, 7.125);
  d.PT = filled(kN, kN, 8.5);
  d.block_sizes = {1, 1};
  auto& c = d.certificate;
  c.residual_sylvester = 1e-16;
  c.residual_G0B = 2e-16;
  c.residual_homogeneity = 3e-16;
  c.residual_GdB = 4e-16;
  c.residual_lmi = 5e-16;
  c.residual_K = 6e-16;
  c.residual_symmetry_X = 7e-16;
  c.lambda_min_X = 0.75;
  c.lambda_min_GdX = 1.25;
  c.min_real_eig_Gd = 1.0;
  c.max_abs_real_eig_M = 1e-14;
  c.cond_X = 2.5;
  c.cond_G0_minus_I = 3.5;
  c.cond_eigenbasis_Gd = std::numeric_limits<double>::infinity();  // non-finite values survive
  return d;
}

// Run 0: kept samples, settled, non-empty event lists.
RunResult sampled_run() {
  RunResult r;
  r.status = RunStatus::settled;
  r.message = "";
  r.settling_time = 1.4999999999987;
  r.settling_time_error_bound = 1.5e-12;
  r.arrival_times = {1.4999999999987, 2.25};
  r.exit_times = {2.0};
  r.epsilons = {1e-3, 1e-6, 1e-9};
  r.epsilon_settling_times = {1.2, 1.45, kNaN};
  r.final_residual = 3e-17;
  r.max_abs_u = 12.5;
  r.steps = 1234;
  r.rhs_evaluations = 5678;
  r.events = 9;
  r.reinitializations = 4;
  r.t = Vector::LinSpaced(kK, 0.0, 0.75);
  r.x = filled(kN, kK, 0.5);  // x(i, k) = 0.5 + 10 i + k
  r.x_measured = r.x.array() + 0.25;
  r.u = filled(kM, kK, -100.0);
  r.r = Vector::LinSpaced(kK, 1.0, 0.0);
  return r;
}

// Run 1: statistics only (keep_samples = false), never settled, no arrivals.
RunResult statistics_only_run() {
  RunResult r;
  r.status = RunStatus::not_settled;
  r.message = "x != 0 at the horizon";
  r.settling_time = kNaN;
  r.settling_time_error_bound = kNaN;
  r.epsilons = {1e-3};
  r.epsilon_settling_times = {kNaN};
  r.final_residual = 0.125;
  r.max_abs_u = 3.0;
  r.steps = 10;
  r.rhs_evaluations = 20;
  r.events = 0;
  r.reinitializations = 1;
  return r;
}

const Vector kX0a = (Vector(2) << 1.0, -2.0).finished();
const Vector kX0b = (Vector(2) << -0.5, 0.25).finished();

RunFileMetadata fake_metadata() {
  RunFileMetadata m;
  m.scenario_text = "plant:\n  A: [[0, 1], [0, 0]]\n  B: [[0], [1]]\nT: 1.5  # \xc2\xb5s? no: seconds\n";
  m.scenario_path = "scenarios/double_integrator.yaml";
  m.engine_version = "0.1.0";
  m.git_revision = "0123456789ab";
  m.created_utc = "2024-05-01T12:34:56Z";
  m.command_line = "ptsim run scenarios/double_integrator.yaml --out runs.h5";
  return m;
}

class RunFile : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (std::filesystem::temp_directory_path() / "ptsim_run_file_XXXXXX").string();
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
    path_ = (dir_ / "runs.h5").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // The standard file: run 0 sampled, run 1 statistics only; closed.
  void write_standard_file() {
    RunFileWriter w(path_, fake_metadata(), fake_design());
    w.write_run(0, kX0a, kSeed0, sampled_run());
    w.write_run(1, kX0b, kSeed1, statistics_only_run());
    EXPECT_EQ(w.runs_written(), 2u);
    w.close();
  }

  std::filesystem::path dir_;
  std::string path_;
};

// ---- tests ----

TEST_F(RunFile, ScenarioGroupHoldsMetadataAttributes) {
  write_standard_file();
  Reader f(path_);
  const auto m = fake_metadata();
  EXPECT_EQ(f.attr_string("/", "format"), "ptsim run file");
  EXPECT_EQ(f.attr_int64("/", "format_version"), ptsim::io::kRunFileFormatVersion);
  EXPECT_EQ(f.attr_string("/scenario", "yaml"), m.scenario_text);
  EXPECT_EQ(f.attr_string("/scenario", "path"), m.scenario_path);
  EXPECT_EQ(f.attr_string("/scenario", "engine_version"), m.engine_version);
  EXPECT_EQ(f.attr_string("/scenario", "git_revision"), m.git_revision);
  EXPECT_EQ(f.attr_string("/scenario", "created_utc"), m.created_utc);
  EXPECT_EQ(f.attr_string("/scenario", "command_line"), m.command_line);
}

TEST_F(RunFile, PlantGroupHoldsTheGivenLabelsOnly) {
  // Without labels: an empty /plant group (readers then show x_1.., u_1..).
  write_standard_file();
  {
    Reader f(path_);
    ASSERT_TRUE(f.exists("/plant"));
    for (const char* name : {"state_names", "state_units", "input_names", "input_units"})
      EXPECT_LE(H5Aexists_by_name(f.file.get(), "/plant", name, H5P_DEFAULT), 0) << name;
  }
  // Given names and units come back verbatim (UTF-8, spaces, an empty unit: dimensionless).
  auto meta = fake_metadata();
  meta.plant_labels.state_names = {"position q", "velocity \xce\xbd"};
  meta.plant_labels.state_units = {"m", ""};
  meta.plant_labels.input_names = {"force F"};
  RunFileWriter(path_, meta, fake_design()).close();
  Reader f(path_);
  EXPECT_EQ(f.attr_strings("/plant", "state_names"), meta.plant_labels.state_names);
  EXPECT_EQ(f.attr_strings("/plant", "state_units"), meta.plant_labels.state_units);
  EXPECT_EQ(f.attr_strings("/plant", "input_names"), meta.plant_labels.input_names);
  EXPECT_LE(H5Aexists_by_name(f.file.get(), "/plant", "input_units", H5P_DEFAULT), 0);
}

TEST_F(RunFile, PlantLabelsOfTheWrongSizeAreRejected) {
  auto meta = fake_metadata();
  meta.plant_labels.input_units = {"N", "N m"};  // m = 1
  try {
    RunFileWriter(path_, meta, fake_design());
    FAIL() << "no error";
  } catch (const ptsim::math::InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("input_units: expected 1 entries, got 2"));
  }
}

TEST_F(RunFile, DesignGroupHoldsEveryMatrixRowMajorAndTheCertificate) {
  write_standard_file();
  Reader f(path_);
  const auto d = fake_design();
  const std::pair<const char*, const Matrix*> matrices[] = {
      {"A", &d.A},   {"B", &d.B}, {"G0", &d.G0}, {"Y0", &d.Y0}, {"Gd", &d.Gd}, {"K0", &d.K0},
      {"A0", &d.A0}, {"X", &d.X}, {"Y", &d.Y},   {"K", &d.K},   {"KT", &d.KT}, {"PT", &d.PT}};
  for (const auto& [name, M] : matrices) {
    SCOPED_TRACE(name);
    const auto a = f.dataset(std::string("/design/") + name);
    ASSERT_EQ(a.shape, (std::vector<hsize_t>{static_cast<hsize_t>(M->rows()), static_cast<hsize_t>(M->cols())}));
    for (Eigen::Index i = 0; i < M->rows(); ++i)
      for (Eigen::Index j = 0; j < M->cols(); ++j)
        EXPECT_EQ(a.at(static_cast<hsize_t>(i), static_cast<hsize_t>(j)), (*M)(i, j)) << i << "," << j;
  }
  EXPECT_EQ(f.dataset("/design/A").at(0, 1), 1.0);  // A(0, 1) at [0, 1]: not transposed
  EXPECT_EQ(f.attr_double("/design", "T"), 1.5);
  EXPECT_EQ(f.attribute_values<int>("/design", "block_sizes", H5T_NATIVE_INT), (std::vector<int>{1, 1}));

  // Every field of certificate_to_json is an attribute of the same name and value.
  const auto cert = ptsim::io::certificate_to_json(d.certificate);
  int numbers = 0;
  for (const auto& [key, value] : cert.items()) {
    if (!value.is_number()) continue;
    EXPECT_TRUE(same(f.attr_double("/design", key), value.get<double>())) << key;
    ++numbers;
  }
  EXPECT_GE(numbers, 13);
  EXPECT_EQ(f.attr_double("/design", "residual_symmetry_X"), 7e-16);
  EXPECT_EQ(f.attr_double("/design", "cond_eigenbasis_Gd"), std::numeric_limits<double>::infinity());
  EXPECT_EQ(f.attr_int64("/design", "valid"), d.certificate.valid() ? 1 : 0);
  EXPECT_EQ(f.attr_strings("/design", "failures"), d.certificate.failures());
}

TEST_F(RunFile, FailuresOfAnInvalidCertificateAreAStringArray) {
  auto d = fake_design();
  d.certificate.lambda_min_X = -1.0;
  ASSERT_FALSE(d.certificate.valid());
  RunFileWriter(path_, fake_metadata(), d).close();
  Reader f(path_);
  EXPECT_EQ(f.attr_int64("/design", "valid"), 0);
  const auto failures = f.attr_strings("/design", "failures");
  EXPECT_EQ(failures, d.certificate.failures());
  EXPECT_FALSE(failures.empty());
}

TEST_F(RunFile, SampledRunIsStoredWithSamplesAsRows) {
  write_standard_file();
  Reader f(path_);
  const RunResult r = sampled_run();
  const auto t = f.dataset("/runs/0/t");
  ASSERT_EQ(t.shape, (std::vector<hsize_t>{kK}));
  for (Eigen::Index k = 0; k < kK; ++k) EXPECT_EQ(t.data[static_cast<std::size_t>(k)], r.t(k));
  const auto rr = f.dataset("/runs/0/r");
  ASSERT_EQ(rr.shape, (std::vector<hsize_t>{kK}));
  for (Eigen::Index k = 0; k < kK; ++k) EXPECT_EQ(rr.data[static_cast<std::size_t>(k)], r.r(k));

  const std::pair<const char*, const Matrix*> samples[] = {
      {"x", &r.x}, {"x_measured", &r.x_measured}, {"u", &r.u}};
  for (const auto& [name, M] : samples) {
    SCOPED_TRACE(name);
    const auto a = f.dataset(std::string("/runs/0/") + name);
    // The file holds the transpose: K x n, row k = sample k.
    ASSERT_EQ(a.shape, (std::vector<hsize_t>{kK, static_cast<hsize_t>(M->rows())}));
    for (Eigen::Index k = 0; k < kK; ++k)
      for (Eigen::Index i = 0; i < M->rows(); ++i)
        EXPECT_EQ(a.at(static_cast<hsize_t>(k), static_cast<hsize_t>(i)), (*M)(i, k));
    const auto st = f.storage(std::string("/runs/0/") + name);
    EXPECT_EQ(st.chunk, (std::vector<hsize_t>{kK, static_cast<hsize_t>(M->rows())}));
    EXPECT_EQ(st.deflate_level, 4);
    EXPECT_TRUE(st.shuffle);
  }
  EXPECT_EQ(f.dataset("/runs/0/x").at(3, 1), 0.5 + 10 + 3);  // x(1, 3) at [3, 1]

  EXPECT_EQ(f.attr_doubles("/runs/0", "x0"), (std::vector<double>{1.0, -2.0}));
  EXPECT_EQ(f.attr_uint64("/runs/0", "seed"), kSeed0);
  EXPECT_EQ(f.attr_string("/runs/0", "status"), "settled");
  EXPECT_EQ(f.attr_string("/runs/0", "message"), "");
  EXPECT_EQ(f.attr_double("/runs/0", "settling_time"), r.settling_time);
  EXPECT_EQ(f.attr_double("/runs/0", "settling_time_error_bound"), r.settling_time_error_bound);
  EXPECT_EQ(f.attr_doubles("/runs/0", "arrival_times"), r.arrival_times);
  EXPECT_EQ(f.attr_doubles("/runs/0", "exit_times"), r.exit_times);
  EXPECT_EQ(f.attr_doubles("/runs/0", "epsilons"), r.epsilons);
  const auto eps_t = f.attr_doubles("/runs/0", "epsilon_settling_times");
  ASSERT_EQ(eps_t.size(), 3u);
  EXPECT_EQ(eps_t[0], 1.2);
  EXPECT_EQ(eps_t[1], 1.45);
  EXPECT_TRUE(std::isnan(eps_t[2]));
  EXPECT_EQ(f.attr_double("/runs/0", "final_residual"), r.final_residual);
  EXPECT_EQ(f.attr_double("/runs/0", "max_abs_u"), r.max_abs_u);
  EXPECT_EQ(f.attr_int64("/runs/0", "steps"), 1234);
  EXPECT_EQ(f.attr_int64("/runs/0", "rhs_evaluations"), 5678);
  EXPECT_EQ(f.attr_int64("/runs/0", "events"), 9);
  EXPECT_EQ(f.attr_int64("/runs/0", "reinitializations"), 4);
}

// An input-delay run (tau > 0) also stores the predictor's samples y (K x n, row k = sample k,
// same storage as x); a delay-free run (empty RunResult::y) has no y dataset; a y of the wrong
// shape is refused naming the dataset.
TEST_F(RunFile, DelayedRunStoresThePredictorSamples) {
  RunResult delayed = sampled_run();
  delayed.y = filled(kN, kK, -7.0);
  {
    RunFileWriter w(path_, fake_metadata(), fake_design());
    w.write_run(0, kX0a, kSeed0, delayed);
    w.write_run(1, kX0b, kSeed1, sampled_run());
    RunResult bad = sampled_run();
    bad.y = filled(kN, kK - 1, 0.0);
    try {
      w.write_run(2, kX0b, kSeed1, bad);
      ADD_FAILURE() << "a y with K - 1 columns was accepted";
    } catch (const ptsim::math::InputError& e) {
      EXPECT_THAT(e.what(), HasSubstr(": y"));
    }
    w.close();
  }
  Reader f(path_);
  const auto y = f.dataset("/runs/0/y");
  ASSERT_EQ(y.shape, (std::vector<hsize_t>{kK, kN}));
  for (Eigen::Index k = 0; k < kK; ++k)
    for (Eigen::Index i = 0; i < kN; ++i)
      EXPECT_EQ(y.at(static_cast<hsize_t>(k), static_cast<hsize_t>(i)), delayed.y(i, k));
  const auto st = f.storage("/runs/0/y");
  EXPECT_EQ(st.deflate_level, 4);
  EXPECT_TRUE(st.shuffle);
  EXPECT_FALSE(f.exists("/runs/1/y"));
  EXPECT_FALSE(f.exists("/runs/2"));
}

TEST_F(RunFile, RunWithoutSamplesHasAttributesOnlyAndEmptyArrays) {
  write_standard_file();
  Reader f(path_);
  EXPECT_EQ(f.links_in("/runs"), 2u);
  EXPECT_EQ(f.links_in("/runs/1"), 0u);  // no datasets
  EXPECT_TRUE(std::isnan(f.attr_double("/runs/1", "settling_time")));
  EXPECT_TRUE(std::isnan(f.attr_double("/runs/1", "settling_time_error_bound")));
  EXPECT_EQ(f.attr_string("/runs/1", "status"), "not_settled");
  EXPECT_EQ(f.attr_string("/runs/1", "message"), "x != 0 at the horizon");
  EXPECT_EQ(f.attr_uint64("/runs/1", "seed"), kSeed1);
  // Empty arrays: a 1-D dataspace of length 0 (shape (0,)), not a scalar or a null dataspace.
  for (const char* name : {"arrival_times", "exit_times"}) {
    const auto [points, rank] = f.attribute_extent("/runs/1", name);
    EXPECT_EQ(points, 0) << name;
    EXPECT_EQ(rank, 1) << name;
  }
  EXPECT_EQ(f.attr_doubles("/runs/1", "epsilons"), (std::vector<double>{1e-3}));
  EXPECT_EQ(f.attr_int64("/runs/1", "reinitializations"), 1);
}

TEST_F(RunFile, SummaryHasOneRowPerRun) {
  write_standard_file();
  Reader f(path_);
  ASSERT_EQ(f.summary_rows(), 2u);
  EXPECT_EQ(f.column<std::uint64_t>("index", H5T_NATIVE_UINT64), (std::vector<std::uint64_t>{0, 1}));
  EXPECT_EQ(f.column<std::uint64_t>("seed", H5T_NATIVE_UINT64),
            (std::vector<std::uint64_t>{kSeed0, kSeed1}));
  EXPECT_EQ(f.column<double>("x0", H5T_NATIVE_DOUBLE, 2),
            (std::vector<double>{1.0, -2.0, -0.5, 0.25}));
  const auto ts = f.column<double>("settling_time", H5T_NATIVE_DOUBLE);
  ASSERT_EQ(ts.size(), 2u);
  EXPECT_EQ(ts[0], sampled_run().settling_time);
  EXPECT_TRUE(std::isnan(ts[1]));  // NaN stored as NaN
  EXPECT_EQ(f.column<std::int32_t>("status", H5T_NATIVE_INT32), (std::vector<std::int32_t>{0, 1}));
  EXPECT_EQ(f.column<double>("final_residual", H5T_NATIVE_DOUBLE), (std::vector<double>{3e-17, 0.125}));
  EXPECT_EQ(f.column<double>("max_abs_u", H5T_NATIVE_DOUBLE), (std::vector<double>{12.5, 3.0}));
  EXPECT_EQ(f.column<std::int64_t>("steps", H5T_NATIVE_INT64), (std::vector<std::int64_t>{1234, 10}));
  EXPECT_EQ(f.column<std::int64_t>("rhs_evaluations", H5T_NATIVE_INT64),
            (std::vector<std::int64_t>{5678, 20}));
  EXPECT_EQ(f.column<std::int64_t>("events", H5T_NATIVE_INT64), (std::vector<std::int64_t>{9, 0}));
  EXPECT_EQ(f.attr_string("/summary", "status_codes"),
            "0 settled, 1 not_settled, 2 solver_failure, 3 event_limit, 4 interrupted");
  // A sweep file's rows are never interrupted (sweep/runner.hpp): its codes stop at 3.
  EXPECT_EQ(ptsim::io::status_codes_text(false),
            "0 settled, 1 not_settled, 2 solver_failure, 3 event_limit");
}

TEST_F(RunFile, StatusCodesFollowRunStatus) {
  EXPECT_EQ(ptsim::io::run_status_code(RunStatus::settled), 0);
  EXPECT_EQ(ptsim::io::run_status_code(RunStatus::not_settled), 1);
  EXPECT_EQ(ptsim::io::run_status_code(RunStatus::solver_failure), 2);
  EXPECT_EQ(ptsim::io::run_status_code(RunStatus::event_limit), 3);
  EXPECT_EQ(ptsim::io::run_status_code(RunStatus::interrupted), 4);
  // The per-run status attribute is simulation::to_string: the names the codes stand for.
  EXPECT_STREQ(ptsim::simulation::to_string(RunStatus::solver_failure), "solver_failure");
  EXPECT_STREQ(ptsim::simulation::to_string(RunStatus::event_limit), "event_limit");
  EXPECT_STREQ(ptsim::simulation::to_string(RunStatus::interrupted), "interrupted");
}

TEST_F(RunFile, RunsMayCompleteOutOfOrder) {
  {
    RunFileWriter w(path_, fake_metadata(), fake_design());
    w.write_run(7, kX0a, 7, statistics_only_run());
    w.write_run(2, kX0b, 2, sampled_run());
  }  // the destructor closes
  Reader f(path_);
  EXPECT_TRUE(f.exists("/runs/7"));
  EXPECT_TRUE(f.exists("/runs/2/x"));
  EXPECT_EQ(f.column<std::uint64_t>("index", H5T_NATIVE_UINT64), (std::vector<std::uint64_t>{7, 2}));
}

TEST_F(RunFile, FileWithoutRunsHasEmptyRunsAndSummary) {
  RunFileWriter w(path_, fake_metadata(), fake_design());
  w.close();
  w.close();  // idempotent
  Reader f(path_);
  EXPECT_EQ(f.links_in("/runs"), 0u);
  EXPECT_EQ(f.summary_rows(), 0u);
  EXPECT_TRUE(f.exists("/design/PT"));
}

TEST_F(RunFile, LargeAttributesAreStored) {
  // > 64 KiB: the limit of compact attribute storage; the 1.8 format stores them densely.
  auto meta = fake_metadata();
  meta.scenario_text = std::string(200000, 'y') + "\n";
  RunResult r = statistics_only_run();
  r.arrival_times.resize(20000);
  for (std::size_t i = 0; i < r.arrival_times.size(); ++i) r.arrival_times[i] = 1e-3 * static_cast<double>(i);
  {
    RunFileWriter w(path_, meta, fake_design());
    w.write_run(0, kX0a, 1, r);
    w.close();
  }
  Reader f(path_);
  EXPECT_EQ(f.attr_string("/scenario", "yaml"), meta.scenario_text);
  EXPECT_EQ(f.attr_doubles("/runs/0", "arrival_times"), r.arrival_times);
}

TEST_F(RunFile, ErrorsNameTheFileTheObjectAndTheCall) {
  RunFileWriter w(path_, fake_metadata(), fake_design());
  w.write_run(0, kX0a, 1, statistics_only_run());
  try {
    w.write_run(0, kX0a, 1, statistics_only_run());
    FAIL() << "a second /runs/0 was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("H5Gcreate2"));
    EXPECT_THAT(e.what(), HasSubstr("/runs/0"));
    EXPECT_THAT(e.what(), HasSubstr(path_));
    EXPECT_THAT(e.what(), HasSubstr("already exists"));  // HDF5's own reason
  }
  w.close();
  EXPECT_THROW(w.write_run(1, kX0a, 1, statistics_only_run()), std::logic_error);

  const std::string bad = (dir_ / "no_such_dir" / "f.h5").string();
  try {
    RunFileWriter(bad, fake_metadata(), fake_design());
    FAIL() << "created a file in a missing directory";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("H5Fcreate"));
    EXPECT_THAT(e.what(), HasSubstr(bad));
  }
}

TEST_F(RunFile, InconsistentSizesAreRejectedWithTheSizes) {
  RunFileWriter w(path_, fake_metadata(), fake_design());
  auto message = [&](const Vector& x0, const RunResult& r) -> std::string {
    try {
      w.write_run(0, x0, 1, r);
    } catch (const ptsim::math::InputError& e) {
      return e.what();
    }
    return "no error";
  };
  EXPECT_THAT(message(Vector::Ones(3), sampled_run()), HasSubstr("x0: expected 2 entries, got 3"));
  RunResult r = sampled_run();
  r.x = Matrix::Zero(kN, kK - 1);
  EXPECT_THAT(message(kX0a, r), HasSubstr("x: expected 2x7, got 2x6"));
  r = sampled_run();
  r.u = Matrix::Zero(2, kK);
  EXPECT_THAT(message(kX0a, r), HasSubstr("u: expected 1x7, got 2x7"));
  r = sampled_run();
  r.r = Vector::Zero(1);
  EXPECT_THAT(message(kX0a, r), HasSubstr("r: expected 7 entries, got 1"));
  // Nothing was written by the rejected calls.
  w.close();
  EXPECT_EQ(Reader(path_).links_in("/runs"), 0u);
}

TEST_F(RunFile, H5dumpReadsTheHeader) {
  if (std::system("command -v h5dump > /dev/null 2>&1") != 0) GTEST_SKIP() << "h5dump not installed";
  write_standard_file();
  EXPECT_EQ(std::system(("h5dump -H '" + path_ + "' > /dev/null").c_str()), 0);
}

TEST_F(RunFile, H5pyReadsTheFileNaturally) {
  if (std::system("/usr/bin/python3 -c 'import h5py' > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "/usr/bin/python3 has no h5py";
  write_standard_file();
  const std::string script = (dir_ / "check.py").string();
  std::ofstream(script) << R"(import math, sys
import h5py, numpy as np
f = h5py.File(sys.argv[1], 'r')
x = f['runs/0/x']
assert x.shape == (7, 2), x.shape
assert np.array_equal(x[:, 0], 0.5 + np.arange(7)), x[:, 0]   # first component over time
assert np.array_equal(x[:, 1], 10.5 + np.arange(7))
assert f['runs/0/u'].shape == (7, 1)
assert f['runs/0/t'].shape == (7,)
assert 'x' not in f['runs/1']
s = f['summary'][:]
assert s.shape == (2,), s.shape
assert s['index'].tolist() == [0, 1]
assert int(s['seed'][0]) == 0xFEDCBA9876543210
assert s['x0'].shape == (2, 2) and s['x0'][1].tolist() == [-0.5, 0.25]
st = s['settling_time']
assert st[0] == 1.4999999999987 and math.isnan(st[1]), st
assert s['status'].tolist() == [0, 1]
a = f['runs/1'].attrs
assert a['arrival_times'].shape == (0,), a['arrival_times']
assert a['status'] == 'not_settled' and isinstance(a['status'], str)
assert int(a['seed']) == 42
assert math.isnan(a['settling_time'])
assert f['runs/0'].attrs['x0'].tolist() == [1.0, -2.0]
assert f['scenario'].attrs['yaml'].startswith('plant:')
assert f['design/A'][0, 1] == 1.0 and f['design/B'].shape == (2, 1)
assert f['design'].attrs['T'] == 1.5
assert f['design'].attrs['valid'] in (0, 1)
assert f['summary'].attrs['status_codes'].startswith('0 settled')
print(st)
)";
  EXPECT_EQ(std::system(("/usr/bin/python3 '" + script + "' '" + path_ + "'").c_str()), 0);
}

// A writer killed (no close, no destructors) after two runs leaves both runs and both summary
// rows: every write_run flushes.
TEST_F(RunFile, KilledWriterKeepsEveryCompletedRun) {
  for (const bool sigkill : {true, false}) {
    SCOPED_TRACE(sigkill ? "SIGKILL" : "_exit");
    std::filesystem::remove(path_);
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      try {
        auto* w = new RunFileWriter(path_, fake_metadata(), fake_design());  // never deleted
        w->write_run(0, kX0a, kSeed0, sampled_run());
        w->write_run(1, kX0b, kSeed1, statistics_only_run());
      } catch (...) {
        _exit(3);
      }
      if (sigkill) raise(SIGKILL);
      _exit(0);
    }
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    if (sigkill) {
      ASSERT_TRUE(WIFSIGNALED(status)) << status;
      EXPECT_EQ(WTERMSIG(status), SIGKILL);
    } else {
      ASSERT_TRUE(WIFEXITED(status)) << status;
      ASSERT_EQ(WEXITSTATUS(status), 0);
    }
    Reader f(path_);
    EXPECT_EQ(f.links_in("/runs"), 2u);
    EXPECT_EQ(f.dataset("/runs/0/x").shape, (std::vector<hsize_t>{kK, kN}));
    EXPECT_EQ(f.dataset("/runs/0/x").at(6, 1), 0.5 + 10 + 6);
    EXPECT_EQ(f.attr_string("/runs/1", "status"), "not_settled");
    ASSERT_EQ(f.summary_rows(), 2u);
    EXPECT_EQ(f.column<std::uint64_t>("seed", H5T_NATIVE_UINT64),
              (std::vector<std::uint64_t>{kSeed0, kSeed1}));
  }
}

}  // namespace
