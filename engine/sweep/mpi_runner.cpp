#include "sweep/mpi_runner.hpp"

#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <thread>

#ifdef PTSIM_WITH_MPI
#include <mpi.h>
#endif

namespace ptsim::sweep::mpi {

bool launched_by_mpirun() {
  return std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMI_SIZE") || std::getenv("PMIX_RANK");
}

#ifndef PTSIM_WITH_MPI

bool available() { return false; }
Session::Session() { throw std::runtime_error("ptsim was built without MPI (PTSIM_WITH_MPI=OFF)"); }
Session::~Session() = default;
int Session::broadcast(int value) const { return value; }
int Session::max_over_ranks(int value) const { return value; }
SweepOutcome execute_sweep_mpi(const Grid& grid, const SweepJob& job, const Session&) {
  return execute_sweep(grid, job);
}

#else

bool available() { return true; }

namespace {

constexpr int kTagRows = 1, kTagEnd = 2;

void check_mpi(int rc, const char* call) {
  if (rc != MPI_SUCCESS) throw std::runtime_error(std::string("MPI: ") + call + " failed");
}

template <class T>
void put(std::vector<char>& b, const T& v) {
  const auto* p = reinterpret_cast<const char*>(&v);
  b.insert(b.end(), p, p + sizeof v);
}
template <class T>
T get(const char*& p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  p += sizeof v;
  return v;
}

std::vector<char> serialise(const std::vector<io::SweepRow>& rows) {
  std::vector<char> b;
  put<std::uint64_t>(b, rows.size());
  for (const auto& r : rows) {
    put(b, r.index), put(b, r.seed), put(b, r.cell);
    put<std::int64_t>(b, static_cast<std::int64_t>(r.status));
    put(b, r.settling_time), put(b, r.settling_time_error_bound), put(b, r.final_residual);
    put(b, r.max_abs_u), put(b, r.steps), put(b, r.rhs_evaluations), put(b, r.events);
    put<std::uint64_t>(b, static_cast<std::uint64_t>(r.x0.size()));
    for (Eigen::Index i = 0; i < r.x0.size(); ++i) put(b, r.x0[i]);
    put<std::uint64_t>(b, r.epsilon_settling_times.size());
    for (double e : r.epsilon_settling_times) put(b, e);
    put<std::uint64_t>(b, r.message.size());
    b.insert(b.end(), r.message.begin(), r.message.end());
  }
  return b;
}

std::vector<io::SweepRow> deserialise(const std::vector<char>& b) {
  const char* p = b.data();
  std::vector<io::SweepRow> rows(get<std::uint64_t>(p));
  for (auto& r : rows) {
    r.index = get<std::uint64_t>(p), r.seed = get<std::uint64_t>(p), r.cell = get<std::uint64_t>(p);
    r.status = static_cast<simulation::RunStatus>(get<std::int64_t>(p));
    r.settling_time = get<double>(p), r.settling_time_error_bound = get<double>(p);
    r.final_residual = get<double>(p), r.max_abs_u = get<double>(p);
    r.steps = get<std::int64_t>(p), r.rhs_evaluations = get<std::int64_t>(p), r.events = get<std::int64_t>(p);
    r.x0.resize(static_cast<Eigen::Index>(get<std::uint64_t>(p)));
    for (Eigen::Index i = 0; i < r.x0.size(); ++i) r.x0[i] = get<double>(p);
    r.epsilon_settling_times.resize(get<std::uint64_t>(p));
    for (double& e : r.epsilon_settling_times) e = get<double>(p);
    const auto len = get<std::uint64_t>(p);
    r.message.assign(p, len);
    p += len;
  }
  return rows;
}

}  // namespace

Session::Session() {
  int provided = 0;
  check_mpi(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
  if (provided < MPI_THREAD_FUNNELED) {
    MPI_Finalize();
    throw std::runtime_error("MPI: the library does not support MPI_THREAD_FUNNELED");
  }
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

Session::~Session() { MPI_Finalize(); }

int Session::broadcast(int value) const {
  check_mpi(MPI_Bcast(&value, 1, MPI_INT, 0, MPI_COMM_WORLD), "MPI_Bcast");
  return value;
}

int Session::max_over_ranks(int value) const {
  int out = value;
  check_mpi(MPI_Allreduce(&value, &out, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD), "MPI_Allreduce");
  return out;
}

SweepOutcome execute_sweep_mpi(const Grid& grid, const SweepJob& job, const Session& session) {
  const int rank = session.rank(), size = session.size();
  SweepOutcome out;
  out.total = grid.total_runs();
  std::unique_ptr<io::SweepFile> file;
  std::vector<std::uint64_t> ranges;  // begin, end pairs
  // 1. Rank 0 opens the file and finds the runs to do; a failure is broadcast as an exit code.
  int status = 0;
  std::exception_ptr error;
  if (rank == 0) {
    try {
      if (!job.resume) {
        file = std::make_unique<io::SweepFile>(
            io::SweepFile::create(job.output, sweep_file_header(grid, job.metadata, job.chunk_size)));
        ranges = {0, out.total};
      } else {
        file = std::make_unique<io::SweepFile>(io::SweepFile::open(job.output, true));
        if (file->scenario_attribute("yaml") != job.metadata.scenario_text)
          throw ResumeMismatch(job.output + ": --resume: the file was written for a different "
                               "scenario text than " + job.metadata.scenario_path +
                               " (resume needs the scenario file unchanged)");
        for (const auto& r : runs_to_do(*file, out.total, &out.present_before))
          ranges.push_back(r.begin), ranges.push_back(r.end);
        file->record_resume(job.metadata.created_utc, job.metadata.command_line);
      }
    } catch (const math::InputError&) {
      status = 2, error = std::current_exception();
    } catch (...) {
      status = 1, error = std::current_exception();
    }
  }
  status = session.broadcast(status);
  if (status != 0) {
    if (rank == 0) std::rethrow_exception(error);
    throw RankAbort{status};
  }
  std::uint64_t count = ranges.size();
  check_mpi(MPI_Bcast(&count, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD), "MPI_Bcast");
  ranges.resize(count);
  if (count) check_mpi(MPI_Bcast(ranges.data(), static_cast<int>(count), MPI_UINT64_T, 0, MPI_COMM_WORLD), "MPI_Bcast");
  std::vector<IndexRange> todo;
  for (std::size_t k = 0; k + 1 < ranges.size(); k += 2) todo.push_back({ranges[k], ranges[k + 1]});
  const auto units = make_units(todo, job.chunk_size);
  std::vector<IndexRange> mine;
  for (std::size_t u = static_cast<std::size_t>(rank); u < units.size(); u += static_cast<std::size_t>(size))
    mine.push_back(units[u]);

  // 2. Compute (every rank) and gather (rank 0).
  std::uint64_t summary[5] = {0, 0, 0, 0, 0};  // present, written, failed, interrupted, complete
  try {
    UnitPool pool(grid, mine, job.threads, job.stop);
    std::vector<io::SweepRow> rows;
    auto take = [&](std::size_t j) {  // the next local unit; false: never
      UnitPool::Take t;
      while ((t = pool.take(j, rows, std::chrono::milliseconds(200))) == UnitPool::Take::pending)
        if (rank == 0 && job.progress) job.progress(out.present_before, out.written + pool.runs_completed(), out.total);
      return t == UnitPool::Take::ready;
    };
    if (rank != 0) {
      for (std::size_t j = 0; j < mine.size(); ++j) {
        if (!take(j)) break;
        const auto bytes = serialise(rows);
        check_mpi(MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_CHAR, 0, kTagRows, MPI_COMM_WORLD), "MPI_Send");
      }
      check_mpi(MPI_Send(nullptr, 0, MPI_CHAR, 0, kTagEnd, MPI_COMM_WORLD), "MPI_Send");
    } else {
      std::vector<bool> ended(static_cast<std::size_t>(size), false);
      std::size_t local = 0;
      std::vector<char> bytes;
      for (std::size_t u = 0; u < units.size(); ++u) {
        const int owner = static_cast<int>(u % static_cast<std::size_t>(size));
        bool have = false;
        if (owner == 0) {
          have = take(local++);
        } else if (!ended[static_cast<std::size_t>(owner)]) {
          MPI_Status st;
          int flag = 0;
          for (;;) {  // poll, so that the progress line keeps moving
            check_mpi(MPI_Iprobe(owner, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st), "MPI_Iprobe");
            if (flag) break;
            if (job.progress) job.progress(out.present_before, out.written, out.total);
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
          }
          int n = 0;
          MPI_Get_count(&st, MPI_CHAR, &n);
          bytes.resize(static_cast<std::size_t>(n));
          check_mpi(MPI_Recv(bytes.data(), n, MPI_CHAR, owner, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "MPI_Recv");
          if (st.MPI_TAG == kTagEnd) {
            ended[static_cast<std::size_t>(owner)] = true;
          } else {
            rows = deserialise(bytes);
            have = true;
          }
        }
        if (!have) {
          out.interrupted = true;
          continue;
        }
        file->append_rows(rows);
        out.written += rows.size();
        if (job.progress) job.progress(out.present_before, out.written, out.total);
      }
      // Ranks that had units left when rank 0's loop ended still owe their end message.
      for (int r = 1; r < size; ++r) {
        if (ended[static_cast<std::size_t>(r)]) continue;
        for (;;) {
          MPI_Status st;
          check_mpi(MPI_Probe(r, MPI_ANY_TAG, MPI_COMM_WORLD, &st), "MPI_Probe");
          int n = 0;
          MPI_Get_count(&st, MPI_CHAR, &n);
          bytes.resize(static_cast<std::size_t>(n));
          check_mpi(MPI_Recv(bytes.data(), n, MPI_CHAR, r, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "MPI_Recv");
          if (st.MPI_TAG == kTagEnd) break;
          // (not reached: a rank sends its units in order and rank 0 took them all)
        }
      }
      out.present = file->rows();
      out.complete = out.present == out.total;
      out.statistics = finish_statistics(*file, grid);
      for (const auto& s : out.statistics) out.failed += static_cast<std::uint64_t>(s.failed);
      file->close();
      summary[0] = out.present, summary[1] = out.written, summary[2] = out.failed;
      summary[3] = out.interrupted, summary[4] = out.complete;
    }
  } catch (...) {
    // A failure inside the loop (HDF5, memory) cannot be recovered across ranks.
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  check_mpi(MPI_Bcast(summary, 5, MPI_UINT64_T, 0, MPI_COMM_WORLD), "MPI_Bcast");
  out.present = summary[0], out.written = summary[1], out.failed = summary[2];
  out.interrupted = summary[3] != 0, out.complete = summary[4] != 0;
  return out;
}

#endif

}  // namespace ptsim::sweep::mpi
