#include "io/hdf5_file.hpp"

#include <fcntl.h>
#include <stdio.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace ptsim::io::hdf5 {
namespace {

// HDF5 closes every id still open from an atexit handler (H5_term_library). After a failed write
// or on a corrupt file, a file whose H5Fclose failed is left half-closed, and that handler then
// dies with SIGSEGV in H5F__close_cb (measured: a sweep whose header flush hit the file-size
// limit; --resume on flipped bytes). Everything a ptsim file promises is flushed when it is
// written, so nothing is lost by letting the process exit without it: the handler is disabled
// before the library is first used (H5dont_atexit must precede every other HDF5 call).
const bool kNoHdf5AtExit = [] {
  H5dont_atexit();
  return true;
}();

// Collects the descriptions of HDF5's error stack, outermost (API) call first.
herr_t collect_error(unsigned /*n*/, const H5E_error2_t* e, void* client) {
  static_cast<std::vector<std::string>*>(client)->push_back(e->desc ? e->desc : "");
  return 0;
}

hid_t native_type(ColumnType t) {
  switch (t) {
    case ColumnType::uint64: return H5T_NATIVE_UINT64;
    case ColumnType::int64: return H5T_NATIVE_INT64;
    case ColumnType::int32: return H5T_NATIVE_INT32;
    case ColumnType::float64: return H5T_NATIVE_DOUBLE;
  }
  throw std::logic_error("hdf5: unknown column type");
}

hid_t file_type(ColumnType t) {
  switch (t) {
    case ColumnType::uint64: return H5T_STD_U64LE;
    case ColumnType::int64: return H5T_STD_I64LE;
    case ColumnType::int32: return H5T_STD_I32LE;
    case ColumnType::float64: return H5T_IEEE_F64LE;
  }
  throw std::logic_error("hdf5: unknown column type");
}

std::size_t type_size(ColumnType t) { return t == ColumnType::int32 ? 4 : 8; }

const char* type_name(ColumnType t) {
  switch (t) {
    case ColumnType::uint64: return "uint64";
    case ColumnType::int64: return "int64";
    case ColumnType::int32: return "int32";
    case ColumnType::float64: return "float64";
  }
  return "?";
}

}  // namespace

void throw_error(const std::string& file, const std::string& object, const char* call) {
  // Best effort: the diagnostics calls below cannot themselves be checked (we are already
  // reporting a failure), so their return codes are deliberately ignored.
  std::vector<std::string> stack;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, collect_error, &stack);
  H5Eclear2(H5E_DEFAULT);
  // The outermost description says what failed, the innermost why ("name already exists").
  std::string message = "HDF5: " + std::string(call) + " failed on " + object + " in file " + file;
  if (!stack.empty()) message += ": " + stack.front();
  if (stack.size() > 1) message += " (" + stack.back() + ")";
  throw std::runtime_error(message);
}

// ---- Handle ----

Handle::Handle(Handle&& other) noexcept : id_(other.id_), closer_(other.closer_) {
  other.id_ = -1;
}

Handle& Handle::operator=(Handle&& other) noexcept {
  if (this != &other) {
    release();
    id_ = other.id_;
    closer_ = other.closer_;
    other.id_ = -1;
  }
  return *this;
}

Handle::~Handle() { release(); }

herr_t Handle::release() {
  if (id_ < 0 || closer_ == nullptr) return 0;
  const herr_t rc = closer_(id_);
  id_ = -1;
  return rc;
}

// ---- Object ----

void Object::close() {
  if (!handle_.valid()) return;
  check(handle_.release(), file_, path_, "close");
}

std::string Object::child_path(const std::string& name) const {
  return path_ == "/" ? "/" + name : path_ + "/" + name;
}

void Object::write_attribute(const std::string& name, hid_t ftype, hid_t mtype, hid_t space,
                             const void* data) {
  const std::string where = path_ + " (attribute " + name + ")";
  const hid_t loc = handle_.get();
  if (check(H5Aexists(loc, name.c_str()), file_, where, "H5Aexists") > 0)
    check(H5Adelete(loc, name.c_str()), file_, where, "H5Adelete");
  Handle attr(check(H5Acreate2(loc, name.c_str(), ftype, space, H5P_DEFAULT, H5P_DEFAULT), file_,
                    where, "H5Acreate2"),
              H5Aclose);
  const hssize_t points = check(H5Sget_simple_extent_npoints(space), file_, where,
                                "H5Sget_simple_extent_npoints");
  if (points > 0) check(H5Awrite(attr.get(), mtype, data), file_, where, "H5Awrite");
  check(attr.release(), file_, where, "H5Aclose");
}

namespace {

// Scalar or 1-D dataspace; `where` names the object for errors.
Handle make_space(const std::string& file, const std::string& where, const hsize_t* n) {
  const hid_t s = n ? H5Screate_simple(1, n, nullptr) : H5Screate(H5S_SCALAR);
  return Handle(check(s, file, where, n ? "H5Screate_simple" : "H5Screate"), H5Sclose);
}

// Variable-length UTF-8 string type.
Handle make_string_type(const std::string& file, const std::string& where) {
  Handle t(check(H5Tcopy(H5T_C_S1), file, where, "H5Tcopy"), H5Tclose);
  check(H5Tset_size(t.get(), H5T_VARIABLE), file, where, "H5Tset_size");
  check(H5Tset_cset(t.get(), H5T_CSET_UTF8), file, where, "H5Tset_cset");
  return t;
}

}  // namespace

void Object::set_attribute(const std::string& name, double value) {
  Handle space = make_space(file_, path_, nullptr);
  write_attribute(name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, space.get(), &value);
}

void Object::set_attribute(const std::string& name, std::int64_t value) {
  Handle space = make_space(file_, path_, nullptr);
  write_attribute(name, H5T_STD_I64LE, H5T_NATIVE_INT64, space.get(), &value);
}

void Object::set_attribute(const std::string& name, std::uint64_t value) {
  Handle space = make_space(file_, path_, nullptr);
  write_attribute(name, H5T_STD_U64LE, H5T_NATIVE_UINT64, space.get(), &value);
}

void Object::set_attribute(const std::string& name, int value) {
  const std::int32_t v = value;
  Handle space = make_space(file_, path_, nullptr);
  write_attribute(name, H5T_STD_I32LE, H5T_NATIVE_INT32, space.get(), &v);
}

void Object::set_attribute(const std::string& name, const std::string& value) {
  Handle type = make_string_type(file_, path_);
  Handle space = make_space(file_, path_, nullptr);
  const char* p = value.c_str();
  write_attribute(name, type.get(), type.get(), space.get(), &p);
}

void Object::set_attribute(const std::string& name, const std::vector<double>& values) {
  const hsize_t n = values.size();
  Handle space = make_space(file_, path_, &n);
  write_attribute(name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, space.get(), values.data());
}

void Object::set_attribute(const std::string& name, const math::Vector& values) {
  const hsize_t n = static_cast<hsize_t>(values.size());
  Handle space = make_space(file_, path_, &n);
  write_attribute(name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, space.get(), values.data());
}

void Object::set_attribute(const std::string& name, const std::vector<int>& values) {
  const std::vector<std::int32_t> v(values.begin(), values.end());
  const hsize_t n = v.size();
  Handle space = make_space(file_, path_, &n);
  write_attribute(name, H5T_STD_I32LE, H5T_NATIVE_INT32, space.get(), v.data());
}

void Object::set_attribute(const std::string& name, const std::vector<std::string>& values) {
  std::vector<const char*> p;
  p.reserve(values.size());
  for (const auto& v : values) p.push_back(v.c_str());
  const hsize_t n = p.size();
  Handle type = make_string_type(file_, path_);
  Handle space = make_space(file_, path_, &n);
  write_attribute(name, type.get(), type.get(), space.get(), p.data());
}

// ---- Group ----

Group Group::create_group(const std::string& name) {
  const std::string path = child_path(name);
  const hid_t g = check(H5Gcreate2(id(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                        file_, path, "H5Gcreate2");
  return Group(Handle(g, H5Gclose), file_, path);
}

void Group::write_doubles(const std::string& name, const double* data, int rank,
                          const hsize_t* dims) {
  const std::string path = child_path(name);
  Handle space(check(H5Screate_simple(rank, dims, nullptr), file_, path, "H5Screate_simple"),
               H5Sclose);
  Handle dcpl(check(H5Pcreate(H5P_DATASET_CREATE), file_, path, "H5Pcreate"), H5Pclose);
  hsize_t total = 1;
  for (int i = 0; i < rank; ++i) total *= dims[i];
  if (total > 0) {
    // Chunks span whole rows: reading x[:, j] or x[k0:k1, :] touches few chunks.
    const hsize_t cols = rank == 2 ? dims[1] : 1;
    hsize_t chunk[2] = {std::min({dims[0], kMaxChunkRows, std::max<hsize_t>(1, kChunkElements / cols)}),
                        cols};
    check(H5Pset_chunk(dcpl.get(), rank, chunk), file_, path, "H5Pset_chunk");
    check(H5Pset_shuffle(dcpl.get()), file_, path, "H5Pset_shuffle");
    check(H5Pset_deflate(dcpl.get(), kDeflateLevel), file_, path, "H5Pset_deflate");
  }
  Handle ds(check(H5Dcreate2(id(), name.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT,
                             dcpl.get(), H5P_DEFAULT),
                  file_, path, "H5Dcreate2"),
            H5Dclose);
  if (total > 0)
    check(H5Dwrite(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), file_, path,
          "H5Dwrite");
  check(ds.release(), file_, path, "H5Dclose");
}

void Group::write_vector(const std::string& name, const math::Vector& values) {
  const hsize_t dims[1] = {static_cast<hsize_t>(values.size())};
  write_doubles(name, values.data(), 1, dims);
}

void Group::write_matrix(const std::string& name, const math::Matrix& M) {
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const RowMajor R = M;
  write_rows(name, R.data(), static_cast<hsize_t>(M.rows()), static_cast<hsize_t>(M.cols()));
}

void Group::write_rows(const std::string& name, const double* data, hsize_t rows, hsize_t cols) {
  const hsize_t dims[2] = {rows, cols};
  write_doubles(name, data, 2, dims);
}

// ---- Table ----

struct Table::Layout {
  struct Field {
    std::string name;
    ColumnType type;
    std::size_t array_size, offset;  // array_size 0: scalar
  };
  std::string path;
  std::vector<Field> fields;
  std::size_t size = 0;  // bytes per row (packed)
};

Table::Row::Row(std::shared_ptr<const Layout> layout)
    : layout_(std::move(layout)), bytes_(layout_->size, 0) {}

unsigned char* Table::Row::field(const std::string& column, ColumnType type,
                                 std::size_t array_size) {
  auto describe = [](ColumnType t, std::size_t k) {
    return std::string(type_name(t)) + (k == 0 ? "" : "[" + std::to_string(k) + "]");
  };
  for (const auto& f : layout_->fields) {
    if (f.name != column) continue;
    if (f.type != type || f.array_size != array_size)
      throw std::logic_error(layout_->path + ": column '" + column + "' is " +
                             describe(f.type, f.array_size) + ", set as " +
                             describe(type, array_size));
    return bytes_.data() + f.offset;
  }
  throw std::logic_error(layout_->path + ": no column '" + column + "'");
}

Table::Row& Table::Row::set_uint64(const std::string& column, std::uint64_t value) {
  std::memcpy(field(column, ColumnType::uint64, 0), &value, sizeof value);
  return *this;
}

Table::Row& Table::Row::set_int64(const std::string& column, std::int64_t value) {
  std::memcpy(field(column, ColumnType::int64, 0), &value, sizeof value);
  return *this;
}

Table::Row& Table::Row::set_int32(const std::string& column, std::int32_t value) {
  std::memcpy(field(column, ColumnType::int32, 0), &value, sizeof value);
  return *this;
}

Table::Row& Table::Row::set_double(const std::string& column, double value) {
  std::memcpy(field(column, ColumnType::float64, 0), &value, sizeof value);
  return *this;
}

Table::Row& Table::Row::set_doubles(const std::string& column, const math::Vector& values) {
  const auto k = static_cast<std::size_t>(values.size());
  if (k == 0) throw std::logic_error(layout_->path + ": column '" + column + "' set to no values");
  unsigned char* p = field(column, ColumnType::float64, k);
  if (k > 0) std::memcpy(p, values.data(), k * sizeof(double));
  return *this;
}

Table::Table(Handle handle, std::string file, std::string path,
             std::shared_ptr<const Layout> layout, Handle memory_type)
    : Object(std::move(handle), std::move(file), std::move(path)),
      layout_(std::move(layout)),
      memory_type_(std::move(memory_type)) {}

void Table::append(const Row& row) {
  if (row.layout_ != layout_) throw std::logic_error(path_ + ": row made by another table");
  const hsize_t start[1] = {rows_}, one[1] = {1}, extent[1] = {rows_ + 1};
  check(H5Dset_extent(id(), extent), file_, path_, "H5Dset_extent");
  Handle fspace(check(H5Dget_space(id()), file_, path_, "H5Dget_space"), H5Sclose);
  check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start, nullptr, one, nullptr), file_,
        path_, "H5Sselect_hyperslab");
  Handle mspace(check(H5Screate_simple(1, one, nullptr), file_, path_, "H5Screate_simple"),
                H5Sclose);
  check(H5Dwrite(id(), memory_type_.get(), mspace.get(), fspace.get(), H5P_DEFAULT,
                 row.bytes_.data()),
        file_, path_, "H5Dwrite");
  rows_ += 1;
}

Table Group::create_table(const std::string& name, const std::vector<Column>& columns,
                          hsize_t chunk_rows) {
  const std::string path = child_path(name);
  auto layout = std::make_shared<Table::Layout>();
  layout->path = path;
  for (const auto& c : columns) {
    layout->fields.push_back({c.name, c.type, c.array_size, layout->size});
    layout->size += std::max<std::size_t>(1, c.array_size) * type_size(c.type);
  }
  // The memory type (native) and the file type (little-endian) have the same packed offsets.
  auto make_compound = [&](hid_t (*base)(ColumnType)) {
    Handle t(check(H5Tcreate(H5T_COMPOUND, layout->size), file_, path, "H5Tcreate"), H5Tclose);
    for (const auto& f : layout->fields) {
      if (f.array_size == 0) {
        check(H5Tinsert(t.get(), f.name.c_str(), f.offset, base(f.type)), file_, path, "H5Tinsert");
      } else {
        const hsize_t dims[1] = {f.array_size};
        Handle a(check(H5Tarray_create2(base(f.type), 1, dims), file_, path, "H5Tarray_create2"),
                 H5Tclose);
        check(H5Tinsert(t.get(), f.name.c_str(), f.offset, a.get()), file_, path, "H5Tinsert");
      }
    }
    return t;
  };
  Handle memory_type = make_compound(native_type);
  Handle ftype = make_compound(file_type);

  const hsize_t dims[1] = {0}, max_dims[1] = {H5S_UNLIMITED}, chunk[1] = {std::max<hsize_t>(1, chunk_rows)};
  Handle space(check(H5Screate_simple(1, dims, max_dims), file_, path, "H5Screate_simple"),
               H5Sclose);
  Handle dcpl(check(H5Pcreate(H5P_DATASET_CREATE), file_, path, "H5Pcreate"), H5Pclose);
  check(H5Pset_chunk(dcpl.get(), 1, chunk), file_, path, "H5Pset_chunk");
  Handle ds(check(H5Dcreate2(id(), name.c_str(), ftype.get(), space.get(), H5P_DEFAULT,
                             dcpl.get(), H5P_DEFAULT),
                  file_, path, "H5Dcreate2"),
            H5Dclose);
  return Table(std::move(ds), file_, path, std::move(layout), std::move(memory_type));
}

// ---- File ----

namespace {

std::string errno_text(int e) { return std::strerror(e); }

// ".<name>.<pid>.tmp" next to `path`: the same file system, so the rename is atomic.
std::string temporary_name(const std::string& path) {
  const std::string::size_type slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? "" : path.substr(0, slash + 1);
  const std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  return dir + "." + name + "." + std::to_string(::getpid()) + ".tmp";
}

}  // namespace

std::string output_conflict(const std::string& path, Existing existing) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return "";  // absent (or unreachable: create() will say)
  if (existing == Existing::refuse) return "exists";
  if (S_ISDIR(st.st_mode)) return "is a directory";
  // HDF5 1.10 holds an exclusive flock on a file open for writing for as long as it is open.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return "";
  std::string problem;
  if (::flock(fd, LOCK_SH | LOCK_NB) != 0 && errno == EWOULDBLOCK)
    problem = "is open for writing by another process";
  ::close(fd);
  return problem;
}

File File::create(const std::string& path, Existing existing) {
  const std::string conflict = output_conflict(path, existing);
  if (!conflict.empty())
    throw std::runtime_error(path + ": " + conflict +
                             (existing == Existing::refuse ? " (refusing to overwrite it)" : ""));
  // The error stack goes into our exceptions; HDF5 need not also print it.
  check(H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr), path, "/", "H5Eset_auto2");
  Handle fapl(check(H5Pcreate(H5P_FILE_ACCESS), path, "/", "H5Pcreate"), H5Pclose);
  check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_V18), path, "/",
        "H5Pset_libver_bounds");
  const std::string temporary = temporary_name(path);
  // H5F_ACC_EXCL: a stale temporary file of this pid is an error, not truncated silently.
  ::unlink(temporary.c_str());
  const hid_t f = check(H5Fcreate(temporary.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, fapl.get()), path,
                        "/", "H5Fcreate");
  File file(Handle(f, H5Fclose), path, "/");
  file.temporary_path_ = temporary;
  file.existing_ = existing;
  return file;
}

File::File(File&& other) noexcept
    : Group(std::move(other)),
      temporary_path_(std::move(other.temporary_path_)),
      existing_(other.existing_),
      published_(other.published_) {
  other.temporary_path_.clear();
}

File& File::operator=(File&& other) noexcept {
  if (this != &other) {
    discard_temporary();
    Group::operator=(std::move(other));
    temporary_path_ = std::move(other.temporary_path_);
    existing_ = other.existing_;
    published_ = other.published_;
    other.temporary_path_.clear();
  }
  return *this;
}

File::~File() { discard_temporary(); }

void File::discard_temporary() noexcept {
  if (temporary_path_.empty()) return;
  ::unlink(temporary_path_.c_str());  // best effort: nothing to report from a destructor
  temporary_path_.clear();
}

void File::publish() {
  if (published_ || temporary_path_.empty()) return;
  flush();
  int rc = 0;
  if (existing_ == Existing::refuse) {
    // Atomic "create if absent": fails with EEXIST if another process made the target meanwhile.
    rc = ::renameat2(AT_FDCWD, temporary_path_.c_str(), AT_FDCWD, file_.c_str(), RENAME_NOREPLACE);
    if (rc != 0 && errno == EINVAL) {  // a file system without RENAME_NOREPLACE
      rc = ::link(temporary_path_.c_str(), file_.c_str());
      if (rc == 0) ::unlink(temporary_path_.c_str());
    }
  } else {
    const std::string conflict = output_conflict(file_, existing_);
    if (!conflict.empty()) {
      discard_temporary();
      throw std::runtime_error(file_ + ": " + conflict + " (not replaced)");
    }
    rc = ::rename(temporary_path_.c_str(), file_.c_str());
  }
  if (rc != 0) {
    const int e = errno;
    discard_temporary();
    throw std::runtime_error(file_ + ": cannot create: " + errno_text(e) +
                             (e == EEXIST ? " (another process created it meanwhile; not replaced)"
                                          : ""));
  }
  temporary_path_.clear();
  published_ = true;
}

void File::reserve(std::uint64_t bytes) {
  void* handle = nullptr;
  check(H5Fget_vfd_handle(id(), H5P_DEFAULT, &handle), file_, path_, "H5Fget_vfd_handle");
  const int fd = *static_cast<int*>(handle);  // the sec2 driver's handle is its descriptor
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw std::runtime_error(file_ + ": fstat: " + errno_text(errno));
  const int rc = ::posix_fallocate(fd, 0, st.st_size + static_cast<off_t>(bytes));
  if (rc != 0)
    throw std::runtime_error(file_ + ": cannot reserve " + std::to_string(bytes) +
                             " bytes for the next write: " + errno_text(rc) +
                             " (the file holds everything written before)");
}

void File::close() {
  Object::close();
  discard_temporary();
}

void File::flush() { check(H5Fflush(id(), H5F_SCOPE_GLOBAL), file_, path_, "H5Fflush"); }

}  // namespace ptsim::io::hdf5
