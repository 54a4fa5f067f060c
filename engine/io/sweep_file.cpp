#include "io/sweep_file.hpp"

#include <algorithm>
#include <cstring>
#include <map>
#include <stdexcept>

#include "io/hdf5_file.hpp"

namespace ptsim::io {
namespace {

constexpr unsigned kRunsDeflateLevel = 1;  // see SweepFile::create
// Disk space reserved for the metadata one append or statistics write changes (B-tree nodes of
// the chunk index, object headers, attributes, heaps: a few kB each).
constexpr std::uint64_t kMetadataReserve = 64 << 10;

using hdf5::check;
using hdf5::Handle;
using simulation::RunStatus;

// Row layout of /messages.
struct MessageLayout {
  static constexpr std::size_t kIndex = 0, kMessage = 8, kSize = 16;
};

// Summary layout (a subset of the members: HDF5 converts by member name).
struct SummaryLayout {
  static constexpr std::size_t kIndex = 0, kCell = 8, kSettling = 16, kResidual = 24, kEstimate = 32,
                               kStatus = 40, kSize = 44;
};

Handle string_type(const std::string& file) {
  Handle t(check(H5Tcopy(H5T_C_S1), file, "/", "H5Tcopy"), H5Tclose);
  check(H5Tset_size(t.get(), H5T_VARIABLE), file, "/", "H5Tset_size");
  check(H5Tset_cset(t.get(), H5T_CSET_UTF8), file, "/", "H5Tset_cset");
  return t;
}

Handle array_type(hid_t base, std::size_t k, const std::string& file) {
  const hsize_t dims[1] = {k};
  return Handle(check(H5Tarray_create2(base, 1, dims), file, "/runs", "H5Tarray_create2"), H5Tclose);
}

void insert(hid_t compound, const char* name, std::size_t offset, hid_t type, const std::string& file) {
  check(H5Tinsert(compound, name, offset, type), file, "/runs", "H5Tinsert");
}

// The row type at the offsets of RowLayout: with `native` the memory type, else the file type
// (little-endian). On a little-endian machine the two are equal and HDF5 copies the chunk as is.
Handle row_type(const RowLayout& L, bool native, const std::string& file) {
  const hid_t u64 = native ? H5T_NATIVE_UINT64 : H5T_STD_U64LE;
  const hid_t i64 = native ? H5T_NATIVE_INT64 : H5T_STD_I64LE;
  const hid_t i32 = native ? H5T_NATIVE_INT32 : H5T_STD_I32LE;
  const hid_t f64 = native ? H5T_NATIVE_DOUBLE : H5T_IEEE_F64LE;
  Handle t(check(H5Tcreate(H5T_COMPOUND, L.size()), file, "/runs", "H5Tcreate"), H5Tclose);
  insert(t.get(), "index", L.kIndex, u64, file);
  insert(t.get(), "seed", L.kSeed, u64, file);
  insert(t.get(), "cell", L.kCell, u64, file);
  Handle x0 = array_type(f64, L.n, file);
  insert(t.get(), "x0", L.kX0, x0.get(), file);
  insert(t.get(), "settling_time", L.settling(), f64, file);
  insert(t.get(), "settling_time_error_bound", L.bound(), f64, file);
  insert(t.get(), "settling_time_error_estimate", L.estimate(), f64, file);
  if (L.E > 0) {
    Handle e = array_type(f64, L.E, file);
    insert(t.get(), "epsilon_settling_times", L.eps(), e.get(), file);
  }
  insert(t.get(), "final_residual", L.residual(), f64, file);
  insert(t.get(), "max_abs_u", L.max_u(), f64, file);
  insert(t.get(), "steps", L.steps(), i64, file);
  insert(t.get(), "rhs_evaluations", L.rhs(), i64, file);
  insert(t.get(), "events", L.events(), i64, file);
  insert(t.get(), "status", L.status(), i32, file);
  return t;
}

// The /messages row type (memory and file: the string is variable-length either way).
Handle message_type(bool native, const std::string& file) {
  using M = MessageLayout;
  Handle t(check(H5Tcreate(H5T_COMPOUND, M::kSize), file, "/messages", "H5Tcreate"), H5Tclose);
  insert(t.get(), "index", M::kIndex, native ? H5T_NATIVE_UINT64 : H5T_STD_U64LE, file);
  Handle s = string_type(file);
  insert(t.get(), "message", M::kMessage, s.get(), file);
  return t;
}

Handle summary_memory_type(const std::string& file) {
  using S = SummaryLayout;
  Handle t(check(H5Tcreate(H5T_COMPOUND, S::kSize), file, "/runs", "H5Tcreate"), H5Tclose);
  insert(t.get(), "index", S::kIndex, H5T_NATIVE_UINT64, file);
  insert(t.get(), "cell", S::kCell, H5T_NATIVE_UINT64, file);
  insert(t.get(), "settling_time", S::kSettling, H5T_NATIVE_DOUBLE, file);
  insert(t.get(), "final_residual", S::kResidual, H5T_NATIVE_DOUBLE, file);
  insert(t.get(), "settling_time_error_estimate", S::kEstimate, H5T_NATIVE_DOUBLE, file);
  insert(t.get(), "status", S::kStatus, H5T_NATIVE_INT32, file);
  return t;
}

Handle index_memory_type(const std::string& file) {
  Handle t(check(H5Tcreate(H5T_COMPOUND, 8), file, "/runs", "H5Tcreate"), H5Tclose);
  insert(t.get(), "index", 0, H5T_NATIVE_UINT64, file);
  return t;
}

RunStatus status_from_code(std::int32_t code) {
  switch (code) {
    case 0: return RunStatus::settled;
    case 1: return RunStatus::not_settled;
    case 2: return RunStatus::solver_failure;
    case 3: return RunStatus::event_limit;
  }
  throw math::InputError("sweep file: unknown status code " + std::to_string(code));
}

// ---- attributes read back --------------------------------------------------------------------

std::string read_string_attribute(hid_t loc, const std::string& name, const std::string& file,
                                  const std::string& where) {
  const std::string w = where + " (attribute " + name + ")";
  if (check(H5Aexists(loc, name.c_str()), file, w, "H5Aexists") <= 0)
    throw math::InputError(file + ": not a ptsim sweep file (" + w + " missing)");
  Handle attr(check(H5Aopen(loc, name.c_str(), H5P_DEFAULT), file, w, "H5Aopen"), H5Aclose);
  Handle type = string_type(file);
  char* value = nullptr;
  check(H5Aread(attr.get(), type.get(), &value), file, w, "H5Aread");
  std::string out = value ? value : "";
  H5free_memory(value);
  return out;
}

template <class T>
T read_scalar_attribute(hid_t loc, const std::string& name, hid_t mem_type, const std::string& file,
                        const std::string& where) {
  const std::string w = where + " (attribute " + name + ")";
  if (check(H5Aexists(loc, name.c_str()), file, w, "H5Aexists") <= 0)
    throw math::InputError(file + ": not a ptsim sweep file (" + w + " missing)");
  Handle attr(check(H5Aopen(loc, name.c_str(), H5P_DEFAULT), file, w, "H5Aopen"), H5Aclose);
  T value{};
  check(H5Aread(attr.get(), mem_type, &value), file, w, "H5Aread");
  return value;
}

// A double-array attribute.
std::vector<double> read_doubles_attribute(hid_t loc, const std::string& name,
                                           const std::string& file, const std::string& where) {
  const std::string w = where + " (attribute " + name + ")";
  Handle attr(check(H5Aopen(loc, name.c_str(), H5P_DEFAULT), file, w, "H5Aopen"), H5Aclose);
  Handle space(check(H5Aget_space(attr.get()), file, w, "H5Aget_space"), H5Sclose);
  const hssize_t k = check(H5Sget_simple_extent_npoints(space.get()), file, w, "npoints");
  std::vector<double> v(static_cast<std::size_t>(k));
  if (k > 0) check(H5Aread(attr.get(), H5T_NATIVE_DOUBLE, v.data()), file, w, "H5Aread");
  return v;
}

// ---- datasets of /cells ----------------------------------------------------------------------

void write_dataset(hdf5::Group& g, const SweepDataset& d) {
  const std::string& file = g.file_name();
  const std::string where = g.path() + "/" + d.name;
  const hsize_t dims[2] = {d.rows, d.cols};
  const int rank = (d.one_dimensional && d.cols == 1) ? 1 : 2;
  Handle space(check(H5Screate_simple(rank, dims, nullptr), file, where, "H5Screate_simple"), H5Sclose);
  const std::size_t count = static_cast<std::size_t>(d.rows * d.cols);
  hid_t ftype = H5T_IEEE_F64LE, mtype = H5T_NATIVE_DOUBLE;
  Handle stype;
  const void* data = nullptr;
  std::vector<const char*> pointers;
  const std::size_t values = std::visit([](const auto& v) { return v.size(); }, d.values);
  if (values != count)
    throw std::logic_error(where + ": " + std::to_string(values) + " values for " + std::to_string(count));
  if (const auto* v = std::get_if<std::vector<double>>(&d.values)) {
    data = v->data();
  } else if (const auto* v = std::get_if<std::vector<std::int64_t>>(&d.values)) {
    ftype = H5T_STD_I64LE;
    mtype = H5T_NATIVE_INT64;
    data = v->data();
  } else {
    stype = string_type(file);
    ftype = mtype = stype.get();
    for (const auto& x : std::get<std::vector<std::string>>(d.values)) pointers.push_back(x.c_str());
    data = pointers.data();
  }
  Handle ds(check(H5Dcreate2(g.id(), d.name.c_str(), ftype, space.get(), H5P_DEFAULT, H5P_DEFAULT,
                             H5P_DEFAULT),
                  file, where, "H5Dcreate2"),
            H5Dclose);
  // A conversion buffer of the dataset's size: HDF5's default is a zeroed 1 MiB per H5Dwrite that
  // converts (the string columns of /cells), about 1 ms of page faults each, ~15 of the ~26 ms
  // a sweep file's creation took (perf, 2026-12-24) -- before the first run of every sweep (and
  // every MPI rank waits for it). 64 bytes hold any element converted here (a string: 16).
  Handle dxpl(check(H5Pcreate(H5P_DATASET_XFER), file, where, "H5Pcreate"), H5Pclose);
  check(H5Pset_buffer(dxpl.get(), std::max<std::size_t>(count, 1) * 64, nullptr, nullptr), file, where,
        "H5Pset_buffer");
  if (count > 0) check(H5Dwrite(ds.get(), mtype, H5S_ALL, H5S_ALL, dxpl.get(), data), file, where, "H5Dwrite");
  check(ds.release(), file, where, "H5Dclose");
}

void write_group_data(hdf5::Group& g, const SweepGroupData& data) {
  for (const auto& a : data.attributes)
    std::visit([&](const auto& value) { g.set_attribute(a.name, value); }, a.value);
  for (const auto& d : data.datasets) write_dataset(g, d);
}

hdf5::Group open_group(hdf5::Group& parent, const std::string& name) {
  const std::string path = parent.path() == "/" ? "/" + name : parent.path() + "/" + name;
  const htri_t exists = H5Lexists(parent.id(), name.c_str(), H5P_DEFAULT);
  if (exists <= 0)
    throw math::InputError(parent.file_name() + ": not a ptsim sweep file (" + path + " missing)");
  return hdf5::Group(Handle(check(H5Gopen2(parent.id(), name.c_str(), H5P_DEFAULT),
                                  parent.file_name(), path, "H5Gopen2"),
                            H5Gclose),
                     parent.file_name(), path);
}

}  // namespace

void RowLayout::pack(const SweepRow& r, unsigned char* p) const {
  const std::int32_t code = run_status_code(r.status);
  std::memcpy(p + kIndex, &r.index, 8);
  std::memcpy(p + kSeed, &r.seed, 8);
  std::memcpy(p + kCell, &r.cell, 8);
  std::memcpy(p + kX0, r.x0.data(), 8 * n);
  std::memcpy(p + settling(), &r.settling_time, 8);
  std::memcpy(p + bound(), &r.settling_time_error_bound, 8);
  std::memcpy(p + estimate(), &r.settling_time_error_estimate, 8);
  if (E > 0) std::memcpy(p + eps(), r.epsilon_settling_times.data(), 8 * E);
  std::memcpy(p + residual(), &r.final_residual, 8);
  std::memcpy(p + max_u(), &r.max_abs_u, 8);
  std::memcpy(p + steps(), &r.steps, 8);
  std::memcpy(p + rhs(), &r.rhs_evaluations, 8);
  std::memcpy(p + events(), &r.events, 8);
  std::memcpy(p + status(), &code, 4);
}

void RowLayout::unpack(const unsigned char* p, SweepRow& r) const {
  std::int32_t code = 0;
  std::memcpy(&r.index, p + kIndex, 8);
  std::memcpy(&r.seed, p + kSeed, 8);
  std::memcpy(&r.cell, p + kCell, 8);
  std::memcpy(&code, p + status(), 4);
  std::memcpy(&r.settling_time, p + settling(), 8);
  std::memcpy(&r.settling_time_error_bound, p + bound(), 8);
  std::memcpy(&r.settling_time_error_estimate, p + estimate(), 8);
  std::memcpy(&r.final_residual, p + residual(), 8);
  std::memcpy(&r.max_abs_u, p + max_u(), 8);
  std::memcpy(&r.steps, p + steps(), 8);
  std::memcpy(&r.rhs_evaluations, p + rhs(), 8);
  std::memcpy(&r.events, p + events(), 8);
  r.status = status_from_code(code);
  r.x0.resize(static_cast<Eigen::Index>(n));
  std::memcpy(r.x0.data(), p + kX0, 8 * n);
  r.epsilon_settling_times.resize(E);
  if (E > 0) std::memcpy(r.epsilon_settling_times.data(), p + eps(), 8 * E);
}

void RowLayout::check(const SweepRow& r, const std::string& file) const {
  if (static_cast<std::size_t>(r.x0.size()) != n)
    throw math::InputError("sweep file " + file + ", run " + std::to_string(r.index) +
                           ": x0: expected " + std::to_string(n) + " entries, got " +
                           std::to_string(r.x0.size()));
  if (r.epsilon_settling_times.size() != E)
    throw math::InputError("sweep file " + file + ", run " + std::to_string(r.index) +
                           ": epsilon_settling_times: expected " + std::to_string(E) +
                           " entries, got " + std::to_string(r.epsilon_settling_times.size()));
}

struct SweepFile::Impl {
  std::string path;
  RowLayout layout;
  hdf5::File file{Handle(), "", "/"};
  hdf5::Group scenario{Handle(), "", ""}, cells{Handle(), "", ""};
  Handle runs, messages;  // the /runs and /messages datasets
  Handle memory_type, summary_type, index_type, message_memory_type;
  std::uint64_t rows = 0, message_rows = 0;
  bool writable = false;
  // index -> message of /messages, read on the first read_rows() and kept up to date after.
  mutable std::map<std::uint64_t, std::string> message_of;
  mutable bool messages_loaded = false;

  void set_rows_written() {
    hdf5::Object obj(Handle(check(H5Dopen2(file.id(), "runs", H5P_DEFAULT), path, "/runs", "H5Dopen2"),
                            H5Dclose),
                     path, "/runs");
    obj.set_attribute("rows_written", rows);
    obj.set_attribute("messages_written", message_rows);
    obj.close();
  }
  void make_types() {
    memory_type = row_type(layout, true, path);
    summary_type = summary_memory_type(path);
    index_type = index_memory_type(path);
    message_memory_type = message_type(true, path);
  }
  // Appends `count` elements of `type` from `data` to the 1-D dataset `ds` of `rows` elements.
  void append(hid_t ds, const char* where, std::uint64_t at, std::uint64_t count, hid_t type,
              const void* data) {
    const hsize_t start[1] = {at}, n[1] = {count}, extent[1] = {at + count};
    check(H5Dset_extent(ds, extent), path, where, "H5Dset_extent");
    Handle fspace(check(H5Dget_space(ds), path, where, "H5Dget_space"), H5Sclose);
    check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start, nullptr, n, nullptr), path,
          where, "H5Sselect_hyperslab");
    Handle mspace(check(H5Screate_simple(1, n, nullptr), path, where, "H5Screate_simple"), H5Sclose);
    check(H5Dwrite(ds, type, mspace.get(), fspace.get(), H5P_DEFAULT, data), path, where, "H5Dwrite");
  }
  void load_messages() const {
    if (messages_loaded) return;
    using M = MessageLayout;
    std::vector<unsigned char> buffer(message_rows * M::kSize, 0);
    if (message_rows > 0) {
      const hsize_t start[1] = {0}, n[1] = {message_rows};
      Handle fspace(check(H5Dget_space(messages.get()), path, "/messages", "H5Dget_space"), H5Sclose);
      check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start, nullptr, n, nullptr), path,
            "/messages", "H5Sselect_hyperslab");
      Handle mspace(check(H5Screate_simple(1, n, nullptr), path, "/messages", "H5Screate_simple"),
                    H5Sclose);
      check(H5Dread(messages.get(), message_memory_type.get(), mspace.get(), fspace.get(),
                    H5P_DEFAULT, buffer.data()),
            path, "/messages", "H5Dread");
      for (std::uint64_t k = 0; k < message_rows; ++k) {
        std::uint64_t index = 0;
        char* text = nullptr;
        std::memcpy(&index, buffer.data() + k * M::kSize + M::kIndex, 8);
        std::memcpy(&text, buffer.data() + k * M::kSize + M::kMessage, sizeof text);
        message_of[index] = text ? text : "";
      }
      check(H5Dvlen_reclaim(message_memory_type.get(), mspace.get(), H5P_DEFAULT, buffer.data()),
            path, "/messages", "H5Dvlen_reclaim");
    }
    messages_loaded = true;
  }
  // Reads rows [begin, begin + count) in memory type `type` into `buffer`.
  void read(std::uint64_t begin, std::uint64_t count, hid_t type, void* buffer) const {
    if (begin + count > rows)
      throw std::out_of_range(path + ": /runs rows [" + std::to_string(begin) + ", " +
                              std::to_string(begin + count) + ") beyond rows_written = " +
                              std::to_string(rows));
    if (count == 0) return;
    const hsize_t start[1] = {begin}, n[1] = {count};
    Handle fspace(check(H5Dget_space(runs.get()), path, "/runs", "H5Dget_space"), H5Sclose);
    check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start, nullptr, n, nullptr), path,
          "/runs", "H5Sselect_hyperslab");
    Handle mspace(check(H5Screate_simple(1, n, nullptr), path, "/runs", "H5Screate_simple"), H5Sclose);
    check(H5Dread(runs.get(), type, mspace.get(), fspace.get(), H5P_DEFAULT, buffer), path,
          "/runs", "H5Dread");
  }
};

std::size_t sweep_row_bytes(std::size_t n, std::size_t E) {
  RowLayout L;
  L.n = n;
  L.E = E;
  return L.size();
}

SweepFile::SweepFile(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SweepFile::~SweepFile() {
  try {
    close();
  } catch (...) {
  }
}
SweepFile::SweepFile(SweepFile&&) noexcept = default;
SweepFile& SweepFile::operator=(SweepFile&&) noexcept = default;

SweepFile SweepFile::create(const std::string& path, const SweepFileHeader& header,
                            hdf5::Existing existing) {
  if (header.designs.empty()) throw math::InputError("sweep file " + path + ": no design");
  const auto& d0 = header.designs.front();
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->writable = true;
  impl->layout.n = static_cast<std::size_t>(d0.A.rows());
  impl->layout.E = header.epsilons.size();
  if (impl->layout.n < 1) throw math::InputError("sweep file " + path + ": design.A is empty");
  impl->file = hdf5::File::create(path, existing);
  hdf5::File& f = impl->file;
  f.set_attribute("format", "ptsim sweep file");
  f.set_attribute("format_version", kSweepFileFormatVersion);
  write_scenario_group(f, header.metadata);
  write_plant_group(f, header.metadata.plant_labels, d0.A.rows(), d0.B.cols());
  {
    hdf5::Group designs = f.create_group("designs");
    for (std::size_t j = 0; j < header.designs.size(); ++j)
      write_design_group(designs, std::to_string(j), header.designs[j]);
    designs.close();
  }
  {
    hdf5::Group cells = f.create_group("cells");
    write_group_data(cells, header.cells);
    cells.close();
  }
  // /runs
  {
    Handle ftype = row_type(impl->layout, false, path);
    const hsize_t dims[1] = {0}, max_dims[1] = {H5S_UNLIMITED},
                  chunk[1] = {std::max<hsize_t>(1, header.chunk_rows)};
    Handle space(check(H5Screate_simple(1, dims, max_dims), path, "/runs", "H5Screate_simple"), H5Sclose);
    Handle dcpl(check(H5Pcreate(H5P_DATASET_CREATE), path, "/runs", "H5Pcreate"), H5Pclose);
    check(H5Pset_chunk(dcpl.get(), 1, chunk), path, "/runs", "H5Pset_chunk");
    check(H5Pset_shuffle(dcpl.get()), path, "/runs", "H5Pset_shuffle");
    // Deflate level 1, not hdf5::kDeflateLevel: the table is compressed by the thread that also
    // hands the workers their units, so compression is the sweep's serial part; level 1 costs 30 %
    // less than level 4 here for a file 1 % larger (5000 sampled runs: 236 vs 233 kB).
    check(H5Pset_deflate(dcpl.get(), kRunsDeflateLevel), path, "/runs", "H5Pset_deflate");
    Handle ds(check(H5Dcreate2(f.id(), "runs", ftype.get(), space.get(), H5P_DEFAULT, dcpl.get(),
                               H5P_DEFAULT),
                    path, "/runs", "H5Dcreate2"),
              H5Dclose);
    hdf5::Object obj(std::move(ds), path, "/runs");
    obj.set_attribute("rows_written", std::uint64_t{0});
    obj.set_attribute("messages_written", std::uint64_t{0});
    obj.set_attribute("epsilons", header.epsilons);
    obj.set_attribute("status_codes", status_codes_text(/*interrupted=*/false));
    obj.set_attribute("chunk_rows", static_cast<std::uint64_t>(header.chunk_rows));
    obj.close();
  }
  // /messages: the non-empty messages of /runs (failed runs), by run index
  {
    Handle ftype = message_type(false, path);
    const hsize_t dims[1] = {0}, max_dims[1] = {H5S_UNLIMITED}, chunk[1] = {64};
    Handle space(check(H5Screate_simple(1, dims, max_dims), path, "/messages", "H5Screate_simple"),
                 H5Sclose);
    Handle dcpl(check(H5Pcreate(H5P_DATASET_CREATE), path, "/messages", "H5Pcreate"), H5Pclose);
    check(H5Pset_chunk(dcpl.get(), 1, chunk), path, "/messages", "H5Pset_chunk");
    Handle ds(check(H5Dcreate2(f.id(), "messages", ftype.get(), space.get(), H5P_DEFAULT,
                               dcpl.get(), H5P_DEFAULT),
                    path, "/messages", "H5Dcreate2"),
              H5Dclose);
    check(ds.release(), path, "/messages", "H5Dclose");
  }
  impl->runs = Handle(check(H5Dopen2(f.id(), "runs", H5P_DEFAULT), path, "/runs", "H5Dopen2"), H5Dclose);
  impl->messages =
      Handle(check(H5Dopen2(f.id(), "messages", H5P_DEFAULT), path, "/messages", "H5Dopen2"), H5Dclose);
  impl->messages_loaded = true;  // a new file has none
  impl->scenario = open_group(f, "scenario");
  impl->cells = open_group(f, "cells");
  impl->make_types();
  f.publish();  // flushes: from here on `path` is a valid (empty) sweep file
  return SweepFile(std::move(impl));
}

SweepFile SweepFile::open(const std::string& path, bool writable) {
  check(H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr), path, "/", "H5Eset_auto2");
  if (H5Fis_hdf5(path.c_str()) <= 0) throw math::InputError(path + ": not an HDF5 file (or cannot open)");
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->writable = writable;
  Handle fapl(check(H5Pcreate(H5P_FILE_ACCESS), path, "/", "H5Pcreate"), H5Pclose);
  check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_V18), path, "/",
        "H5Pset_libver_bounds");
  const hid_t fid = check(H5Fopen(path.c_str(), writable ? H5F_ACC_RDWR : H5F_ACC_RDONLY, fapl.get()),
                          path, "/", "H5Fopen");
  impl->file = hdf5::File(Handle(fid, H5Fclose), path, "/");
  const std::string format = read_string_attribute(fid, "format", path, "/");
  if (format != "ptsim sweep file")
    throw math::InputError(path + ": not a ptsim sweep file (format is \"" + format + "\")");
  const int version = read_scalar_attribute<int>(fid, "format_version", H5T_NATIVE_INT, path, "/");
  if (version != kSweepFileFormatVersion)
    throw math::InputError(path + ": ptsim sweep file format_version " + std::to_string(version) +
                           "; this ptsim reads version " + std::to_string(kSweepFileFormatVersion) +
                           " (rerun the sweep)");
  impl->scenario = open_group(impl->file, "scenario");
  impl->cells = open_group(impl->file, "cells");
  if (H5Lexists(fid, "runs", H5P_DEFAULT) <= 0)
    throw math::InputError(path + ": not a ptsim sweep file (/runs missing)");
  impl->runs = Handle(check(H5Dopen2(fid, "runs", H5P_DEFAULT), path, "/runs", "H5Dopen2"), H5Dclose);
  impl->rows = read_scalar_attribute<std::uint64_t>(impl->runs.get(), "rows_written",
                                                    H5T_NATIVE_UINT64, path, "/runs");
  impl->message_rows = read_scalar_attribute<std::uint64_t>(impl->runs.get(), "messages_written",
                                                            H5T_NATIVE_UINT64, path, "/runs");
  if (H5Lexists(fid, "messages", H5P_DEFAULT) <= 0)
    throw math::InputError(path + ": not a ptsim sweep file (/messages missing)");
  impl->messages =
      Handle(check(H5Dopen2(fid, "messages", H5P_DEFAULT), path, "/messages", "H5Dopen2"), H5Dclose);
  impl->layout.E = read_doubles_attribute(impl->runs.get(), "epsilons", path, "/runs").size();
  {
    Handle ftype(check(H5Dget_type(impl->runs.get()), path, "/runs", "H5Dget_type"), H5Tclose);
    const int k = check(H5Tget_member_index(ftype.get(), "x0"), path, "/runs", "H5Tget_member_index");
    Handle x0t(check(H5Tget_member_type(ftype.get(), static_cast<unsigned>(k)), path, "/runs",
                     "H5Tget_member_type"),
               H5Tclose);
    impl->layout.n = H5Tget_size(x0t.get()) / 8;
  }
  Handle fspace(check(H5Dget_space(impl->runs.get()), path, "/runs", "H5Dget_space"), H5Sclose);
  hsize_t extent[1] = {0};
  check(H5Sget_simple_extent_dims(fspace.get(), extent, nullptr), path, "/runs", "H5Sget_simple_extent_dims");
  if (impl->rows > extent[0])
    throw math::InputError(path + ": /runs rows_written = " + std::to_string(impl->rows) +
                           " exceeds the dataset's " + std::to_string(extent[0]) + " rows");
  if (writable && extent[0] > impl->rows) {  // a chunk a killed writer did not finish
    const hsize_t keep[1] = {impl->rows};
    check(H5Dset_extent(impl->runs.get(), keep), path, "/runs", "H5Dset_extent");
  }
  {
    Handle mspace(check(H5Dget_space(impl->messages.get()), path, "/messages", "H5Dget_space"),
                  H5Sclose);
    hsize_t mextent[1] = {0};
    check(H5Sget_simple_extent_dims(mspace.get(), mextent, nullptr), path, "/messages",
          "H5Sget_simple_extent_dims");
    if (impl->message_rows > mextent[0])
      throw math::InputError(path + ": /runs messages_written = " +
                             std::to_string(impl->message_rows) + " exceeds /messages' " +
                             std::to_string(mextent[0]) + " rows");
    if (writable && mextent[0] > impl->message_rows) {  // the same for its messages
      const hsize_t keep[1] = {impl->message_rows};
      check(H5Dset_extent(impl->messages.get(), keep), path, "/messages", "H5Dset_extent");
    }
  }
  impl->make_types();
  return SweepFile(std::move(impl));
}

const std::string& SweepFile::path() const { return impl_->path; }
std::size_t SweepFile::state_size() const { return impl_->layout.n; }
std::size_t SweepFile::epsilon_count() const { return impl_->layout.E; }
std::uint64_t SweepFile::rows() const { return impl_->rows; }

void SweepFile::append_rows(const std::vector<SweepRow>& rows) {
  Impl& s = *impl_;
  if (!s.file.is_open()) throw std::logic_error("SweepFile::append_rows after close()");
  if (!s.writable) throw std::logic_error("SweepFile::append_rows on a read-only file");
  if (rows.empty()) return;
  const RowLayout& L = s.layout;
  std::vector<unsigned char> buffer(rows.size() * L.size(), 0);
  std::vector<unsigned char> messages;  // MessageLayout rows of the non-empty messages
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const SweepRow& r = rows[k];
    L.check(r, s.path);
    L.pack(r, buffer.data() + k * L.size());
    if (!r.message.empty()) {
      unsigned char m[MessageLayout::kSize];
      const char* text = r.message.c_str();
      std::memcpy(m + MessageLayout::kIndex, &r.index, 8);
      std::memcpy(m + MessageLayout::kMessage, &text, sizeof text);
      messages.insert(messages.end(), m, m + MessageLayout::kSize);
    }
  }
  // Messages first, then the rows, a flush, and only then both counts and a second flush: a
  // process killed anywhere in between, or a write that fails (a full disk: the first flush
  // throws with the errno text), leaves counts that name only chunks that are on disk (open()
  // trims what lies beyond them, so --resume continues once there is space again).
  const std::uint64_t message_count = messages.size() / MessageLayout::kSize;
  // Disk space first (hdf5::File::reserve): the rows may straddle two HDF5 chunks of /runs, the
  // messages go to the global heap, and the B-tree, object header and attribute updates take
  // far less than kMetadataReserve; a full disk then fails here, before any write.
  Handle dcpl(check(H5Dget_create_plist(s.runs.get()), s.path, "/runs", "H5Dget_create_plist"),
              H5Pclose);
  hsize_t chunk_rows[1] = {0};
  check(H5Pget_chunk(dcpl.get(), 1, chunk_rows), s.path, "/runs", "H5Pget_chunk");
  std::uint64_t need = 2 * chunk_rows[0] * L.size() + messages.size() + kMetadataReserve;
  for (const SweepRow& r : rows) need += r.message.size();
  s.file.reserve(need);
  if (message_count > 0)
    s.append(s.messages.get(), "/messages", s.message_rows, message_count,
             s.message_memory_type.get(), messages.data());
  s.append(s.runs.get(), "/runs", s.rows, rows.size(), s.memory_type.get(), buffer.data());
  s.file.flush();
  s.rows += rows.size();
  s.message_rows += message_count;
  if (s.messages_loaded)
    for (const SweepRow& r : rows)
      if (!r.message.empty()) s.message_of[r.index] = r.message;
  s.set_rows_written();
  s.file.flush();
}

std::vector<SweepRow> SweepFile::read_rows(std::uint64_t begin, std::uint64_t count) const {
  const Impl& s = *impl_;
  const RowLayout& L = s.layout;
  std::vector<unsigned char> buffer(count * L.size(), 0);
  s.read(begin, count, s.memory_type.get(), buffer.data());
  std::vector<SweepRow> out(count);
  for (std::size_t k = 0; k < count; ++k) {
    L.unpack(buffer.data() + k * L.size(), out[k]);
  }
  if (count > 0) {
    s.load_messages();
    for (SweepRow& r : out) {
      const auto it = s.message_of.find(r.index);
      if (it != s.message_of.end()) r.message = it->second;
    }
  }
  return out;
}

std::vector<std::uint64_t> SweepFile::read_indices() const {
  std::vector<std::uint64_t> out(impl_->rows);
  impl_->read(0, impl_->rows, impl_->index_type.get(), out.data());
  return out;
}

std::vector<SweepRowSummary> SweepFile::read_summaries(std::uint64_t begin, std::uint64_t count) const {
  using S = SummaryLayout;
  std::vector<unsigned char> buffer(count * S::kSize);
  impl_->read(begin, count, impl_->summary_type.get(), buffer.data());
  std::vector<SweepRowSummary> out(count);
  for (std::size_t k = 0; k < count; ++k) {
    const unsigned char* p = buffer.data() + k * S::kSize;
    std::int32_t status = 0;
    std::memcpy(&out[k].index, p + S::kIndex, 8);
    std::memcpy(&out[k].cell, p + S::kCell, 8);
    std::memcpy(&out[k].settling_time, p + S::kSettling, 8);
    std::memcpy(&out[k].final_residual, p + S::kResidual, 8);
    std::memcpy(&out[k].settling_time_error_estimate, p + S::kEstimate, 8);
    std::memcpy(&status, p + S::kStatus, 4);
    out[k].status = status_from_code(status);
  }
  return out;
}

std::string SweepFile::scenario_attribute(const std::string& name) const {
  return read_string_attribute(impl_->scenario.id(), name, impl_->path, "/scenario");
}

void SweepFile::record_resume(const std::string& utc, const std::string& command_line) {
  Impl& s = *impl_;
  int count = 0;
  if (H5Aexists(s.scenario.id(), "resume_count") > 0)
    count = read_scalar_attribute<int>(s.scenario.id(), "resume_count", H5T_NATIVE_INT, s.path,
                                       "/scenario");
  s.file.reserve(kMetadataReserve);
  s.scenario.set_attribute("resume_count", count + 1);
  s.scenario.set_attribute("resumed_utc", utc);
  s.scenario.set_attribute("resume_command_line", command_line);
  s.file.flush();
}

std::uint64_t SweepFile::cells_attribute_uint64(const std::string& name) const {
  return read_scalar_attribute<std::uint64_t>(impl_->cells.id(), name, H5T_NATIVE_UINT64,
                                              impl_->path, "/cells");
}

void SweepFile::write_statistics(const SweepGroupData& statistics) {
  Impl& s = *impl_;
  std::uint64_t need = kMetadataReserve;
  for (const auto& d : statistics.datasets) {
    need += 8 * d.rows * d.cols;
    if (const auto* texts = std::get_if<std::vector<std::string>>(&d.values))
      for (const auto& text : *texts) need += text.size() + 16;
  }
  s.file.reserve(need);
  if (H5Lexists(s.cells.id(), "statistics", H5P_DEFAULT) > 0)
    check(H5Ldelete(s.cells.id(), "statistics", H5P_DEFAULT), s.path, "/cells/statistics", "H5Ldelete");
  hdf5::Group g = s.cells.create_group("statistics");
  write_group_data(g, statistics);
  g.close();
  s.file.flush();
}

void SweepFile::close() {
  if (!impl_ || !impl_->file.is_open()) return;
  impl_->memory_type.release();
  impl_->summary_type.release();
  impl_->index_type.release();
  impl_->message_memory_type.release();
  impl_->runs.release();
  impl_->messages.release();
  impl_->cells.close();
  impl_->scenario.close();
  impl_->file.close();
}

}  // namespace ptsim::io
