#pragma once
// A small RAII layer over the HDF5 C API (1.10): files, groups, datasets of doubles, attributes
// and an extendible compound table -- what the run files need (run_file.hpp), nothing more.
//
// Errors. Every HDF5 call's return code goes through one helper, check(): a negative hid_t,
// herr_t or htri_t throws std::runtime_error
//     "HDF5: <call> failed for <object path> in file <file>: <HDF5's error stack>"
// HDF5's automatic printing of error stacks to stderr is switched off when the first file is
// created or opened (the stack goes into the exception instead). Destructors close their handle
// and, being noexcept, ignore a failing close; Object::close() closes explicitly and checks.
//
// Conventions.
//  - 2-D datasets are row-major as in the math: a rows x cols matrix M has shape (rows, cols)
//    and M(i, j) is element [i, j] (Eigen's column-major storage is transposed on write).
//  - Strings are variable-length UTF-8 (h5py reads them as str).
//  - Integers and doubles are stored as little-endian standard types (H5T_STD_U64LE,
//    H5T_STD_I64LE, H5T_STD_I32LE, H5T_IEEE_F64LE).
//  - Empty arrays (attributes or datasets) have a zero-length simple dataspace, shape (0,):
//    h5py reads them as empty numpy arrays.
//  - Non-empty datasets are chunked (at most kMaxChunkRows rows and ~1 MiB per chunk) and
//    compressed with shuffle + deflate level 4.
//  - Files use the HDF5 1.8 object format (H5F_LIBVER_V18 for both bounds): readable by every
//    HDF5 >= 1.8 and h5py, and attributes may exceed 64 KiB (dense attribute storage).
// Not thread-safe: use one File (and its objects) from one thread at a time.

#include <hdf5.h>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "math/linalg.hpp"

namespace ptsim::io::hdf5 {

// Throws the std::runtime_error described above. Called by check() only.
[[noreturn]] void throw_error(const std::string& file, const std::string& object, const char* call);

// The one place where HDF5 return codes are checked (hid_t, herr_t and htri_t are all negative
// on failure). Returns rc, so that check(H5Dcreate2(...), ...) yields the new id.
template <class Rc>
Rc check(Rc rc, const std::string& file, const std::string& object, const char* call) {
  if (rc < 0) throw_error(file, object, call);
  return rc;
}

// Owns one hid_t together with the function that closes it (H5Fclose, H5Dclose, ...).
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Handle(Handle&& other) noexcept;
  Handle& operator=(Handle&& other) noexcept;
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle();  // closes, ignoring the return code

  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  // Closes now and returns the closer's return code (0 if nothing was open).
  herr_t release();

 private:
  hid_t id_ = -1;
  Closer closer_ = nullptr;
};

// Chunk height of the sample datasets: min(rows, kMaxChunkRows, max(1, kChunkElements / cols)).
inline constexpr hsize_t kMaxChunkRows = 4096;
inline constexpr hsize_t kChunkElements = 131072;  // 1 MiB of doubles
inline constexpr unsigned kDeflateLevel = 4;

// Anything with attributes: a file (its root group), a group, a table.
class Object {
 public:
  // Takes ownership of `handle`, the object at `path` in file `file` (names for error messages).
  Object(Handle handle, std::string file, std::string path)
      : handle_(std::move(handle)), file_(std::move(file)), path_(std::move(path)) {}

  const std::string& file_name() const { return file_; }
  const std::string& path() const { return path_; }
  hid_t id() const { return handle_.get(); }
  bool is_open() const { return handle_.valid(); }
  // Closes the handle, checking the return code (no-op if already closed).
  void close();

  // Attributes; an existing attribute of the same name is replaced.
  void set_attribute(const std::string& name, double value);
  void set_attribute(const std::string& name, std::int64_t value);
  void set_attribute(const std::string& name, std::uint64_t value);
  void set_attribute(const std::string& name, int value);
  void set_attribute(const std::string& name, const std::string& value);
  void set_attribute(const std::string& name, const char* value) { set_attribute(name, std::string(value)); }
  // 1-D arrays, possibly empty (zero-length dataspace).
  void set_attribute(const std::string& name, const std::vector<double>& values);
  void set_attribute(const std::string& name, const math::Vector& values);
  void set_attribute(const std::string& name, const std::vector<int>& values);
  void set_attribute(const std::string& name, const std::vector<std::string>& values);

 protected:
  std::string child_path(const std::string& name) const;
  // Writes attribute `name` of dataspace `space` from `data` (in memory type `mem_type`).
  void write_attribute(const std::string& name, hid_t file_type, hid_t mem_type, hid_t space,
                       const void* data);

  Handle handle_;
  std::string file_, path_;
};

// Column types of a Table. array_size k >= 1 makes the column a fixed-size array of k values
// (h5py: table[:]['x0'] has shape (rows, k)); 0 makes it a scalar.
enum class ColumnType { uint64, int64, int32, float64 };
struct Column {
  std::string name;
  ColumnType type = ColumnType::float64;
  std::size_t array_size = 0;
};

// An extendible 1-D dataset of a packed compound type, one element per row, appended one row at
// a time (h5py: f['table'][:]['column']).
class Table : public Object {
 public:
  struct Layout;  // column offsets and types, shared with the rows
  // One row's bytes; columns not set are zero.
  class Row {
   public:
    Row& set_uint64(const std::string& column, std::uint64_t value);
    Row& set_int64(const std::string& column, std::int64_t value);
    Row& set_int32(const std::string& column, std::int32_t value);
    Row& set_double(const std::string& column, double value);
    // An array column; values.size() must equal the column's array_size.
    Row& set_doubles(const std::string& column, const math::Vector& values);

   private:
    friend class Table;
    explicit Row(std::shared_ptr<const Layout> layout);
    unsigned char* field(const std::string& column, ColumnType type, std::size_t array_size);
    std::shared_ptr<const Layout> layout_;
    std::vector<unsigned char> bytes_;
  };

  Row make_row() const { return Row(layout_); }
  // Extends the dataset by one row and writes it.
  void append(const Row& row);
  hsize_t rows() const { return rows_; }

 private:
  friend class Group;
  Table(Handle handle, std::string file, std::string path, std::shared_ptr<const Layout> layout,
        Handle memory_type);
  std::shared_ptr<const Layout> layout_;
  Handle memory_type_;
  hsize_t rows_ = 0;
};

class Group : public Object {
 public:
  using Object::Object;
  Group create_group(const std::string& name);
  // Datasets of doubles, written whole and closed (checked) before returning.
  // 1-D dataset of shape (size,).
  void write_vector(const std::string& name, const math::Vector& values);
  // 2-D dataset of shape (rows, cols) holding M(i, j) at [i, j].
  void write_matrix(const std::string& name, const math::Matrix& M);
  // 2-D dataset of shape (rows, cols) from rows * cols doubles in row-major order.
  void write_rows(const std::string& name, const double* data, hsize_t rows, hsize_t cols);
  // Empty extendible table (shape (0,)), chunks of chunk_rows rows.
  Table create_table(const std::string& name, const std::vector<Column>& columns,
                     hsize_t chunk_rows = 256);

 private:
  void write_doubles(const std::string& name, const double* data, int rank, const hsize_t* dims);
};

// What File::create does about a file already at the target path.
enum class Existing {
  refuse,   // the output must not exist (checked again, atomically, when the file is published)
  replace,  // replace it (--force, or a sweep file being rewritten), unless a writer has it open
};

// The problem with replacing or creating `path` now, or "" if none: "exists" (for refuse) or "is
// open for writing by another process" (HDF5's lock on it is held; probed with a shared flock).
std::string output_conflict(const std::string& path, Existing existing);

// A file, seen as its root group "/". Attributes set on it belong to the root group.
//
// Outputs are never destroyed by accident: create() writes a new file under a temporary name in
// the target's directory (".<name>.<pid>.tmp") and publish() renames it to the target (atomic on
// POSIX file systems): until then the target, if any, is untouched, and a second writer of the
// same target can neither truncate nor replace a file that is being written. A File destroyed or
// closed unpublished removes its temporary file (a process killed by SIGKILL leaves it behind).
class File : public Group {
 public:
  // Creates the temporary file for writing; throws std::runtime_error naming `path` if
  // output_conflict(path, existing) reports one or HDF5 fails.
  static File create(const std::string& path, Existing existing);
  // Flushes and renames the temporary file to the target path (once; later calls do nothing).
  // Throws std::runtime_error with the errno text if the target appeared meanwhile (refuse), is
  // now open by a writer (replace) or the rename fails; the temporary file is then removed.
  void publish();
  bool published() const { return published_; }
  File(File&& other) noexcept;
  File& operator=(File&& other) noexcept;
  ~File();
  // Writes every buffered object and raw data to the file (H5Fflush, global scope): a process
  // killed afterwards leaves a readable file with everything written so far.
  void flush();
  // Reserves `bytes` of disk space past the end of the file (posix_fallocate), so that the HDF5
  // writes of the next operation land in allocated blocks and cannot fail half-way: on a full
  // disk (or above the file-size limit) this throws std::runtime_error with the errno text
  // *before* anything is written, and the file stays consistent. HDF5 returns the unused space
  // when it next flushes (it truncates the file to its allocated size).
  void reserve(std::uint64_t bytes);
  // Closes (checked); an unpublished file's temporary file is removed.
  void close();

  using Group::Group;

 private:
  void discard_temporary() noexcept;
  std::string temporary_path_;  // empty once published, or for a file not made by create()
  Existing existing_ = Existing::refuse;
  bool published_ = false;
};

}  // namespace ptsim::io::hdf5
