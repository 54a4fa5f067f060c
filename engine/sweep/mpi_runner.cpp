#include "sweep/mpi_runner.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <deque>
#include <memory>
#include <cstring>
#include <stdexcept>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <dirent.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#ifdef PTSIM_WITH_MPI
#include <mpi.h>
#endif

namespace ptsim::sweep::mpi {

bool launched_by_mpirun() {
  return std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMI_SIZE") || std::getenv("PMIX_RANK");
}

// PMIx (under Open MPI 4.1; the server is mpirun) sends its requests over a loopback TCP socket
// without TCP_NODELAY. In MPI_Finalize a rank sends four small messages in a row that get no
// reply (event-handler deregistrations) before the finalize request; Nagle's algorithm holds each
// until the previous one is acknowledged, and the server's kernel delays that ACK by its 40 ms
// delayed-ACK timer: MPI_Finalize took 0.061 s of wall time against 0.005 s of CPU (one rank,
// 2026-12-24), 0.018 s with TCP_NODELAY on the socket (0.068 -> 0.027 s with two ranks). The
// option changes only when the kernel sends what PMIx has written, never what it sends.
namespace {

// One "tcp4://host:port" or "tcp6://[host]:port" of a PMIx server URI, as a socket address.
struct ServerAddress {
  int family = 0;
  unsigned char address[16] = {};
  int port = 0;
};

// Every tcp4:// and tcp6:// address in the URI ("<namespace>.<rank>;tcp4://127.0.0.1:44491", or
// several separated by ';'); the ones it cannot read are left out.
std::vector<ServerAddress> server_addresses(const std::string& uri) {
  std::vector<ServerAddress> out;
  for (std::size_t at = uri.find("tcp"); at != std::string::npos; at = uri.find("tcp", at + 3)) {
    ServerAddress a;
    if (uri.compare(at, 7, "tcp4://") == 0)
      a.family = AF_INET;
    else if (uri.compare(at, 7, "tcp6://") == 0)
      a.family = AF_INET6;
    else
      continue;
    const std::string address = uri.substr(at + 7, uri.find(';', at) - (at + 7));  // host:port
    const std::size_t colon = address.rfind(':');
    if (colon == std::string::npos) continue;
    std::string host = address.substr(0, colon);
    if (host.size() >= 2 && host.front() == '[') host = host.substr(1, host.size() - 2);
    a.port = std::atoi(address.c_str() + colon + 1);
    if (a.port > 0 && ::inet_pton(a.family, host.c_str(), a.address) == 1) out.push_back(a);
  }
  return out;
}

bool is_peer(const sockaddr_storage& peer, const ServerAddress& a) {
  if (peer.ss_family != a.family) return false;
  if (a.family == AF_INET) {
    const auto* in = reinterpret_cast<const sockaddr_in*>(&peer);
    return ntohs(in->sin_port) == a.port && std::memcmp(&in->sin_addr, a.address, 4) == 0;
  }
  const auto* in = reinterpret_cast<const sockaddr_in6*>(&peer);
  return ntohs(in->sin6_port) == a.port && std::memcmp(&in->sin6_addr, a.address, 16) == 0;
}

}  // namespace

int send_to_pmix_server_without_delay() {
  const char* uri = nullptr;
  for (const char* name : {"PMIX_SERVER_URI41", "PMIX_SERVER_URI4", "PMIX_SERVER_URI3", "PMIX_SERVER_URI21",
                           "PMIX_SERVER_URI2"})
    if ((uri = std::getenv(name))) break;
  if (!uri) return 0;
  const std::vector<ServerAddress> servers = server_addresses(uri);
  if (servers.empty()) return 0;
  DIR* dir = ::opendir("/proc/self/fd");
  if (!dir) return 0;
  int set = 0;
  while (const dirent* entry = ::readdir(dir)) {
    char* end = nullptr;
    const long fd = std::strtol(entry->d_name, &end, 10);
    if (end == entry->d_name || *end != '\0' || fd == ::dirfd(dir)) continue;
    sockaddr_storage peer{};
    socklen_t length = sizeof peer;
    if (::getpeername(static_cast<int>(fd), reinterpret_cast<sockaddr*>(&peer), &length) != 0) continue;
    const int one = 1;
    for (const ServerAddress& a : servers)
      if (is_peer(peer, a) && ::setsockopt(static_cast<int>(fd), IPPROTO_TCP, TCP_NODELAY, &one, sizeof one) == 0) {
        ++set;
        break;
      }
  }
  ::closedir(dir);
  return set;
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

// Messages: a rank asks rank 0 for at most some runs (kTagRequest: how many, <= kRunsPerBlock),
// rank 0 answers with a block of consecutive runs (kTagRuns: begin, end; empty = no more), the
// rank sends the rows of the runs it completed (kTagRows) and, once it has no runs left, how many
// it was given and did not compute (kTagEnd: stopped).
constexpr int kTagRequest = 1, kTagRuns = 2, kTagRows = 3, kTagEnd = 4;

void check_mpi(int rc, const char* call) {
  if (rc != MPI_SUCCESS) throw std::runtime_error(std::string("MPI: ") + call + " failed");
}

io::RowLayout row_layout(const Grid& grid) {
  io::RowLayout L;
  L.n = static_cast<std::size_t>(grid.initial_state(0).size());
  L.E = grid.scenario().output.epsilons.size();
  return L;
}

void put_u64(std::vector<unsigned char>& b, std::uint64_t v) {
  const auto* p = reinterpret_cast<const unsigned char*>(&v);
  b.insert(b.end(), p, p + 8);
}
std::uint64_t get_u64(const unsigned char*& p) {
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  p += 8;
  return v;
}

// A kTagRows message: count, the rows packed as in /runs (io::RowLayout), their seconds, then
// (position, length, text) for each row with a message.
std::vector<unsigned char> pack_runs(const io::RowLayout& L, const std::vector<ComputedRun>& runs) {
  std::vector<unsigned char> b;
  put_u64(b, runs.size());
  const std::size_t rows_at = b.size();
  b.resize(rows_at + runs.size() * (L.size() + 8));
  for (std::size_t k = 0; k < runs.size(); ++k) {
    L.pack(runs[k].row, b.data() + rows_at + k * L.size());
    std::memcpy(b.data() + rows_at + runs.size() * L.size() + 8 * k, &runs[k].seconds, 8);
  }
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const std::string& m = runs[k].row.message;
    if (m.empty()) continue;
    put_u64(b, k);
    put_u64(b, m.size());
    b.insert(b.end(), m.begin(), m.end());
  }
  return b;
}

std::vector<ComputedRun> unpack_runs(const io::RowLayout& L, const std::vector<unsigned char>& b) {
  const unsigned char* p = b.data();
  const unsigned char* const end = b.data() + b.size();
  std::vector<ComputedRun> runs(get_u64(p));
  for (std::size_t k = 0; k < runs.size(); ++k) {
    L.unpack(p + k * L.size(), runs[k].row);
    std::memcpy(&runs[k].seconds, p + runs.size() * L.size() + 8 * k, 8);
  }
  p += runs.size() * (L.size() + 8);
  while (p < end) {
    const std::uint64_t k = get_u64(p), length = get_u64(p);
    runs.at(k).row.message.assign(reinterpret_cast<const char*>(p), length);
    p += length;
  }
  return runs;
}

// Waits for a non-blocking collective, sleeping between tests: Open MPI's blocking collectives
// poll a core until every rank has arrived, and ranks wait in them for rank 0's file creation
// at the start and its statistics at the end (tens of ms each); on a shared machine that core
// is the working ranks' (a rank waiting 0.5 s in MPI_Bcast took 0.18 s of CPU at load 6, 0.04 s
// here). A sleep of 0.5 ms delays each collective by at most that.
void wait_without_spinning(MPI_Request& request, const char* call) {
  for (;;) {
    int done = 0;
    check_mpi(MPI_Test(&request, &done, MPI_STATUS_IGNORE), call);
    if (done) return;
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
}

void broadcast_from_rank_zero(void* data, int count, MPI_Datatype type) {
  MPI_Request request;
  check_mpi(MPI_Ibcast(data, count, type, 0, MPI_COMM_WORLD, &request), "MPI_Ibcast");
  wait_without_spinning(request, "MPI_Ibcast");
}

std::vector<unsigned char> receive(const MPI_Status& st) {
  int n = 0;
  MPI_Get_count(&st, MPI_BYTE, &n);
  std::vector<unsigned char> bytes(static_cast<std::size_t>(n));
  check_mpi(MPI_Recv(bytes.data(), n, MPI_BYTE, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
            "MPI_Recv");
  return bytes;
}

// Rank 0's view of the other ranks (run_units polls it on the writer thread).
class OtherRanks final : public RemoteWorkers {
 public:
  OtherRanks(int size, io::RowLayout layout) : size_(size), layout_(layout) {}

  void poll(RunDispenser& dispenser, std::size_t units_written,
            const std::function<void(ComputedRun)>& deliver) override {
    for (;;) {
      int flag = 0;
      MPI_Status st;
      check_mpi(MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st), "MPI_Iprobe");
      if (!flag) break;
      const auto bytes = receive(st);
      if (st.MPI_TAG == kTagRequest) {
        std::uint64_t runs = kRunsPerBlock;
        if (bytes.size() == 8) std::memcpy(&runs, bytes.data(), 8);
        requests_.push_back({st.MPI_SOURCE, std::clamp<std::uint64_t>(runs, 1, kRunsPerBlock)});
      } else if (st.MPI_TAG == kTagRows) {
        for (auto& run : unpack_runs(layout_, bytes)) deliver(std::move(run));
      } else if (st.MPI_TAG == kTagEnd) {
        std::uint64_t lost = 0;
        std::memcpy(&lost, bytes.data(), 8);
        lost_ += lost;
        ++ended_;
      }
    }
    // Every request is answered, with runs or (nothing more to hand out) an empty block; a
    // request the window holds back waits for the next poll.
    while (!requests_.empty()) {
      const IndexRange r = dispenser.next(requests_.front().runs, units_written);
      if (r.empty() && !dispenser.exhausted()) break;
      const std::uint64_t block[2] = {r.begin, r.end};
      check_mpi(MPI_Send(block, 2, MPI_UINT64_T, requests_.front().rank, kTagRuns, MPI_COMM_WORLD), "MPI_Send");
      requests_.pop_front();
    }
  }
  bool finished() const override { return ended_ == size_ - 1; }
  std::uint64_t lost() const override { return lost_; }

 private:
  int size_;
  io::RowLayout layout_;
  struct Request {
    int rank;
    std::uint64_t runs;  // at most
  };
  std::deque<Request> requests_;  // unanswered, in arrival order
  int ended_ = 0;
  std::uint64_t lost_ = 0;
};

// A rank other than 0: asks for blocks of runs while it has few queued (RunsAhead), computes
// them with its pool and sends their rows back, until rank 0 has no more (or a stop signal).
void work_for_rank_zero(const Grid& grid, const SweepJob& job) {
  const io::RowLayout layout = row_layout(grid);
  const unsigned threads = std::max(1u, job.threads);
  RunsAhead runs_ahead(threads);
  RunPool pool(grid, threads, job.stop);
  std::deque<std::uint64_t> outstanding;  // the runs asked for by each request not yet answered
  std::uint64_t asked = 0, lost = 0;      // their sum; runs not computed
  bool no_more = false, closed = false;
  std::vector<ComputedRun> done;
  for (;;) {
    const bool stopping = job.stop && job.stop();
    const std::uint64_t ahead = runs_ahead.runs();
    for (std::uint64_t have = pool.queued() + asked; !no_more && !stopping && have < ahead;) {
      const std::uint64_t want = std::min(kRunsPerBlock, ahead - have);
      check_mpi(MPI_Send(&want, 8, MPI_BYTE, 0, kTagRequest, MPI_COMM_WORLD), "MPI_Send");
      outstanding.push_back(want);
      asked += want;
      have += want;
    }
    for (;;) {
      int flag = 0;
      MPI_Status st;
      check_mpi(MPI_Iprobe(0, kTagRuns, MPI_COMM_WORLD, &flag, &st), "MPI_Iprobe");
      if (!flag) break;
      std::uint64_t block[2] = {0, 0};
      check_mpi(MPI_Recv(block, 2, MPI_UINT64_T, 0, kTagRuns, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "MPI_Recv");
      asked -= outstanding.front();
      outstanding.pop_front();
      const IndexRange r{block[0], block[1]};
      if (r.empty())
        no_more = true;
      else if (stopping)
        lost += r.size();
      else
        pool.feed(r);
    }
    if (!closed && (no_more || stopping)) {
      pool.close();
      closed = true;
    }
    done.clear();
    pool.drain(done, threads * kRunsPerBlock, (ahead + 1) / 2, kRemotePollInterval);
    for (const auto& d : done) runs_ahead.record(d.seconds);
    if (!done.empty()) {
      const auto bytes = pack_runs(layout, done);
      check_mpi(MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, 0, kTagRows, MPI_COMM_WORLD),
                "MPI_Send");
    }
    if (closed && outstanding.empty() && pool.finished()) {
      lost += pool.dropped();
      check_mpi(MPI_Send(&lost, 8, MPI_BYTE, 0, kTagEnd, MPI_COMM_WORLD), "MPI_Send");
      return;
    }
  }
}

// Open MPI picks its point-to-point layer (pml) by opening every candidate: UCX and cm (with its
// libfabric/PSM transports) probe for network devices, ~0.2 s of MPI_Init per rank before ob1 is
// chosen anyway on a machine without such devices (measured: MPI_Init 0.31 s against 0.10 s
// with pml ob1, two ranks on one machine, 2026-12-24; excluding only ucx or only cm saves about
// half) -- a seventh of a 1.5 s sweep -- and buys nothing when every rank is on one machine,
// where ob1 uses shared memory (btl vader) for the few small messages of a sweep. So when mpirun
// says that every rank is local (OMPI_COMM_WORLD_LOCAL_SIZE equal to OMPI_COMM_WORLD_SIZE), ob1
// is the default. Only a default: an explicit choice (`mpirun --mca pml ucx`, OMPI_MCA_pml in
// the environment) is kept, though one in an mca-params.conf file is not (the environment
// outranks files); runs on several machines are left to Open MPI.
//
// PMIx's job data store (gds) likewise: by default each rank attaches to mpirun's shared-memory
// store (ds21/ds12), which mpirun creates and zeroes (several MiB, in its PMIx thread) when the
// first rank connects -- 24 ms of mpirun's CPU time out of 105 ms for two ranks of an MPI
// program that only initialises and finalises (2026-12-24), time the ranks' cores give up on a
// 2-core machine. With the hash store (PMIX_MCA_gds=hash; part of every PMIx) a rank gets the
// few values it needs in messages and mpirun never creates the segments: 105 -> 81 ms. A gds
// chosen by the user (PMIX_MCA_gds in the environment, `mpirun -x PMIX_MCA_gds=...`) is kept.
void prefer_one_machine_defaults() {
  const char* size = std::getenv("OMPI_COMM_WORLD_SIZE");
  const char* local = std::getenv("OMPI_COMM_WORLD_LOCAL_SIZE");
  if (!size || !local || std::strcmp(size, local) != 0) return;
  ::setenv("OMPI_MCA_pml", "ob1", 0);
  ::setenv("PMIX_MCA_gds", "hash", 0);
}

}  // namespace

Session::Session() {
  prefer_one_machine_defaults();
  int provided = 0;
  check_mpi(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
  if (provided < MPI_THREAD_FUNNELED) {
    MPI_Finalize();
    throw std::runtime_error("MPI: the library does not support MPI_THREAD_FUNNELED");
  }
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  MPI_Comm local = MPI_COMM_NULL;
  check_mpi(MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &local),
            "MPI_Comm_split_type");
  MPI_Comm_size(local, &local_size_);
  MPI_Comm_free(&local);
  send_to_pmix_server_without_delay();
}

Session::~Session() { MPI_Finalize(); }

int Session::broadcast(int value) const {
  broadcast_from_rank_zero(&value, 1, MPI_INT);
  return value;
}

int Session::max_over_ranks(int value) const {
  int out = value;
  MPI_Request request;
  check_mpi(MPI_Iallreduce(&value, &out, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD, &request), "MPI_Iallreduce");
  wait_without_spinning(request, "MPI_Iallreduce");
  return out;
}

SweepOutcome execute_sweep_mpi(const Grid& grid, const SweepJob& job, const Session& session) {
  const int rank = session.rank(), size = session.size();
  // 1. Rank 0 opens the file (the one open-or-resume path); a failure is broadcast as an exit code.
  std::unique_ptr<OpenedSweep> opened;
  int status = 0;
  std::exception_ptr error;
  if (rank == 0) {
    try {
      opened = std::make_unique<OpenedSweep>(open_or_resume(grid, job));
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
  // 2. Rank 0 hands out the runs, computes some itself and writes; the others compute.
  SweepOutcome out;
  std::uint64_t summary[6] = {0, 0, 0, 0, 0, 0};  // present, written, failed, interrupted, complete, before
  try {
    if (rank == 0) {
      OtherRanks others(size, row_layout(grid));
      out = run_opened_sweep(grid, job, std::move(*opened), &others);
      summary[0] = out.present, summary[1] = out.written, summary[2] = out.failed;
      summary[3] = out.interrupted, summary[4] = out.complete, summary[5] = out.present_before;
    } else {
      work_for_rank_zero(grid, job);
    }
  } catch (...) {
    // A failure inside the loop (HDF5, memory) cannot be recovered across ranks.
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  broadcast_from_rank_zero(summary, 6, MPI_UINT64_T);
  out.total = grid.total_runs();
  out.present = summary[0], out.written = summary[1], out.failed = summary[2];
  out.interrupted = summary[3] != 0, out.complete = summary[4] != 0, out.present_before = summary[5];
  return out;
}

#endif

}  // namespace ptsim::sweep::mpi
