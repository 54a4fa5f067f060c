#include "sweep/mpi_runner.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <deque>
#include <memory>
#include <cerrno>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <stdexcept>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <dirent.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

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

namespace {
// The environment variable's value, or "" if unset.
std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v ? v : "";
}
}  // namespace

bool one_machine_sockets() {
  const std::string size = env("OMPI_COMM_WORLD_SIZE");
  return !size.empty() && size == env("OMPI_COMM_WORLD_LOCAL_SIZE") && !env("OMPI_COMM_WORLD_RANK").empty() &&
         !env("PMIX_NAMESPACE").empty() && !env("PMIX_SERVER_TMPDIR").empty() &&
         env("PTSIM_SWEEP_TRANSPORT") != "mpi";
}

// A message between ranks: its sender, tag and bytes.
struct Message {
  int from = 0, tag = 0;
  std::vector<unsigned char> bytes;
};
inline constexpr int kAny = -1;

// The ranks' message carrier. Only the main thread of a rank calls it. Point-to-point messages
// between a pair of ranks with the same tag arrive in the order sent.
class Link {
 public:
  virtual ~Link() = default;
  virtual void send(int to, int tag, const void* data, std::size_t bytes) = 0;
  // The first waiting message from `from` with `tag` (kAny: any rank, any tag); false if none
  // has arrived yet (never blocks).
  virtual bool try_receive(int from, int tag, Message& m) = 0;
  // Rank 0's bytes on every rank, and the largest value over the ranks on every rank; both wait
  // without spinning a core.
  virtual void broadcast(void* data, std::size_t bytes) = 0;
  virtual int max_over_ranks(int value) = 0;
  // Ends every rank (a failure inside the sweep that cannot be recovered across ranks).
  [[noreturn]] virtual void abort(int exit_code) = 0;
};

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
// it was given and did not compute (kTagEnd: stopped). The sockets' collectives use kTagReduce
// (to rank 0) and kTagBroadcast (from it).
constexpr int kTagRequest = 1, kTagRuns = 2, kTagRows = 3, kTagEnd = 4, kTagReduce = 5, kTagBroadcast = 6;

void check_mpi(int rc, const char* call) {
  if (rc != MPI_SUCCESS) throw std::runtime_error(std::string("MPI: ") + call + " failed");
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

// The ranks over MPI (MPI_COMM_WORLD).
class MpiLink final : public Link {
 public:
  void send(int to, int tag, const void* data, std::size_t bytes) override {
    check_mpi(MPI_Send(data, static_cast<int>(bytes), MPI_BYTE, to, tag, MPI_COMM_WORLD), "MPI_Send");
  }
  bool try_receive(int from, int tag, Message& m) override {
    int flag = 0;
    MPI_Status st;
    check_mpi(MPI_Iprobe(from == kAny ? MPI_ANY_SOURCE : from, tag == kAny ? MPI_ANY_TAG : tag, MPI_COMM_WORLD,
                         &flag, &st),
              "MPI_Iprobe");
    if (!flag) return false;
    int n = 0;
    MPI_Get_count(&st, MPI_BYTE, &n);
    m.from = st.MPI_SOURCE, m.tag = st.MPI_TAG;
    m.bytes.resize(static_cast<std::size_t>(n));
    check_mpi(MPI_Recv(m.bytes.data(), n, MPI_BYTE, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
              "MPI_Recv");
    return true;
  }
  void broadcast(void* data, std::size_t bytes) override {
    MPI_Request request;
    check_mpi(MPI_Ibcast(data, static_cast<int>(bytes), MPI_BYTE, 0, MPI_COMM_WORLD, &request), "MPI_Ibcast");
    wait_without_spinning(request, "MPI_Ibcast");
  }
  int max_over_ranks(int value) override {
    int out = value;
    MPI_Request request;
    check_mpi(MPI_Iallreduce(&value, &out, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD, &request), "MPI_Iallreduce");
    wait_without_spinning(request, "MPI_Iallreduce");
    return out;
  }
  [[noreturn]] void abort(int exit_code) override {
    MPI_Abort(MPI_COMM_WORLD, exit_code);
    std::_Exit(exit_code);
  }
};

// The ranks of one machine over Unix-domain stream sockets: every other rank connects to rank 0
// (a star, as the protocol is), at an abstract socket name (no file to remove, gone with the
// process) made from the job's id and its mpirun's session directory, unique among the jobs on
// the machine. Rank 0 accepts only its own user's processes (SO_PEERCRED) that greet it with the
// job's name. A message is a 16-byte header (tag, length) and its bytes. Sends block (the
// messages are small and every rank reads between runs); receives never do, except in the
// collectives, which wait in poll() without spinning. A rank whose socket closes before the end
// has failed (it or mpirun reported it): rank 0 throws, the others end with exit 1.
class LocalLink final : public Link {
 public:
  LocalLink(int rank, int size, const std::string& job) : rank_(rank), size_(size), fds_(size, -1), inbox_(size) {
    if (size_ <= 1) return;
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    const std::string name = socket_name(job);  // address.sun_path[0] stays '\0': abstract
    std::memcpy(address.sun_path + 1, name.data(), name.size());
    const auto length = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + 1 + name.size());
    const std::uint64_t greeting[2] = {job_key(job), static_cast<std::uint64_t>(rank_)};
    if (rank_ == 0) {
      const int listener = checked(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0), "socket");
      if (::bind(listener, reinterpret_cast<const sockaddr*>(&address), length) != 0 ||
          ::listen(listener, size_) != 0) {
        const int e = errno;
        ::close(listener);
        fail("bind " + name, e);
      }
      for (int accepted = 0; accepted < size_ - 1;) {
        const int fd = ::accept4(listener, nullptr, nullptr, SOCK_CLOEXEC);
        if (fd < 0 && errno == EINTR) continue;
        checked(fd, "accept");
        ucred peer{};
        socklen_t n = sizeof peer;
        std::uint64_t hello[2] = {0, 0};
        if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &peer, &n) == 0 && peer.uid == ::getuid() &&
            read_all(fd, hello, sizeof hello) && hello[0] == greeting[0] && hello[1] >= 1 &&
            hello[1] < static_cast<std::uint64_t>(size_) && fds_[hello[1]] < 0) {
          fds_[hello[1]] = fd;
          ++accepted;
        } else {
          ::close(fd);  // not a rank of this job
        }
      }
      ::close(listener);
    } else {
      // Rank 0 may not listen yet (it starts at the same time): try again every millisecond.
      constexpr int kAttempts = 60000;
      for (int attempt = 0;; ++attempt) {
        const int fd = checked(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0), "socket");
        if (::connect(fd, reinterpret_cast<const sockaddr*>(&address), length) == 0) {
          fds_[0] = fd;
          break;
        }
        const int e = errno;
        ::close(fd);
        if ((e != ECONNREFUSED && e != ENOENT && e != EINTR && e != EAGAIN) || attempt >= kAttempts)
          fail("connect to rank 0 at " + name, e);
        ::usleep(1000);
      }
      write_all(fds_[0], greeting, sizeof greeting);
    }
  }
  ~LocalLink() override {
    for (int fd : fds_)
      if (fd >= 0) ::close(fd);
  }

  void send(int to, int tag, const void* data, std::size_t bytes) override {
    const std::uint64_t header[2] = {static_cast<std::uint64_t>(tag), bytes};
    write_all(fds_.at(to), header, sizeof header);
    write_all(fds_[to], data, bytes);
  }
  bool try_receive(int from, int tag, Message& m) override {
    for (int r = 0; r < size_; ++r) {
      if ((from != kAny && r != from) || fds_[r] < 0) continue;
      pump(r);
      Inbox& in = inbox_[r];
      for (auto it = in.messages.begin(); it != in.messages.end(); ++it)
        if (tag == kAny || it->tag == tag) {
          m = std::move(*it);
          in.messages.erase(it);
          return true;
        }
      if (in.closed) {
        if (rank_ != 0) throw RankAbort{1};  // rank 0 ended: it reported why
        throw std::runtime_error("rank " + std::to_string(r) + " left the sweep before its end");
      }
    }
    return false;
  }
  void broadcast(void* data, std::size_t bytes) override {
    if (rank_ == 0) {
      for (int r = 1; r < size_; ++r) send(r, kTagBroadcast, data, bytes);
      return;
    }
    const Message m = wait_for(0, kTagBroadcast);
    if (m.bytes.size() != bytes) throw std::runtime_error("rank 0's broadcast has the wrong size");
    std::memcpy(data, m.bytes.data(), bytes);
  }
  int max_over_ranks(int value) override {
    if (rank_ != 0) {
      send(0, kTagReduce, &value, sizeof value);
    } else {
      for (int r = 1; r < size_; ++r) {
        int v = 0;
        const Message m = wait_for(r, kTagReduce);
        std::memcpy(&v, m.bytes.data(), std::min(m.bytes.size(), sizeof v));
        value = std::max(value, v);
      }
    }
    broadcast(&value, sizeof value);
    return value;
  }
  [[noreturn]] void abort(int exit_code) override {
    std::fflush(nullptr);
    std::_Exit(exit_code);  // the other ranks see their socket close
  }

 private:
  struct Inbox {
    std::vector<unsigned char> buffer;  // bytes read, not yet a whole message
    std::deque<Message> messages;
    bool closed = false;
  };

  // FNV-1a of the job's name: the greeting's key, and the socket's name (sun_path holds 107).
  static std::uint64_t job_key(const std::string& job) {
    std::uint64_t h = 1469598103934665603ull;
    for (unsigned char c : job) h = (h ^ c) * 1099511628211ull;
    return h;
  }
  static std::string socket_name(const std::string& job) {
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(job_key(job)));
    return "ptsim-sweep-" + std::string(hex) + "-" + std::to_string(::getuid());
  }
  [[noreturn]] static void fail(const std::string& what, int e) {
    throw std::runtime_error("ranks' sockets: " + what + ": " + std::strerror(e));
  }
  static int checked(int rc, const char* call) {
    if (rc < 0) fail(call, errno);
    return rc;
  }
  static void write_all(int fd, const void* data, std::size_t bytes) {
    const auto* p = static_cast<const unsigned char*>(data);
    while (bytes > 0) {
      const ssize_t n = ::send(fd, p, bytes, MSG_NOSIGNAL);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        if (errno == EPIPE || errno == ECONNRESET) throw RankAbort{1};  // the peer ended
        fail("send", errno);
      }
      p += n, bytes -= static_cast<std::size_t>(n);
    }
  }
  static bool read_all(int fd, void* data, std::size_t bytes) {
    auto* p = static_cast<unsigned char*>(data);
    while (bytes > 0) {
      const ssize_t n = ::recv(fd, p, bytes, 0);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return false;
      p += n, bytes -= static_cast<std::size_t>(n);
    }
    return true;
  }
  // Reads what has arrived from rank r without blocking and cuts it into messages.
  void pump(int r) {
    Inbox& in = inbox_[r];
    unsigned char chunk[65536];
    while (!in.closed) {
      const ssize_t n = ::recv(fds_[r], chunk, sizeof chunk, MSG_DONTWAIT);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
      if (n <= 0) {
        in.closed = true;
        break;
      }
      in.buffer.insert(in.buffer.end(), chunk, chunk + n);
    }
    std::size_t at = 0;
    while (in.buffer.size() - at >= 16) {
      std::uint64_t header[2];
      std::memcpy(header, in.buffer.data() + at, 16);
      if (in.buffer.size() - at - 16 < header[1]) break;
      Message m;
      m.from = r, m.tag = static_cast<int>(header[0]);
      m.bytes.assign(in.buffer.begin() + static_cast<std::ptrdiff_t>(at + 16),
                     in.buffer.begin() + static_cast<std::ptrdiff_t>(at + 16 + header[1]));
      in.messages.push_back(std::move(m));
      at += 16 + header[1];
    }
    in.buffer.erase(in.buffer.begin(), in.buffer.begin() + static_cast<std::ptrdiff_t>(at));
  }
  // The next message from rank r with the tag, waiting in poll() for it.
  Message wait_for(int r, int tag) {
    Message m;
    while (!try_receive(r, tag, m)) {
      pollfd p{fds_[r], POLLIN, 0};
      ::poll(&p, 1, -1);  // EINTR (a stop signal): look again
    }
    return m;
  }

  int rank_, size_;
  std::vector<int> fds_;  // by rank: rank 0 holds every other rank's, the others rank 0's
  std::vector<Inbox> inbox_;
};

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

// Rank 0's view of the other ranks (run_units polls it on the writer thread).
class OtherRanks final : public RemoteWorkers {
 public:
  OtherRanks(Link& link, int size, io::RowLayout layout) : link_(link), size_(size), layout_(layout) {}

  void poll(RunDispenser& dispenser, std::size_t units_written,
            const std::function<void(ComputedRun)>& deliver) override {
    Message m;
    while (link_.try_receive(kAny, kAny, m)) {
      if (m.tag == kTagRequest) {
        std::uint64_t runs = kRunsPerBlock;
        if (m.bytes.size() == 8) std::memcpy(&runs, m.bytes.data(), 8);
        requests_.push_back({m.from, std::clamp<std::uint64_t>(runs, 1, kRunsPerBlock)});
      } else if (m.tag == kTagRows) {
        for (auto& run : unpack_runs(layout_, m.bytes)) deliver(std::move(run));
      } else if (m.tag == kTagEnd) {
        std::uint64_t lost = 0;
        std::memcpy(&lost, m.bytes.data(), std::min<std::size_t>(8, m.bytes.size()));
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
      link_.send(requests_.front().rank, kTagRuns, block, sizeof block);
      requests_.pop_front();
    }
  }
  bool finished() const override { return ended_ == size_ - 1; }
  std::uint64_t lost() const override { return lost_; }

 private:
  Link& link_;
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
void work_for_rank_zero(Link& link, const Grid& grid, const SweepJob& job) {
  const io::RowLayout layout = row_layout(grid);
  const unsigned threads = std::max(1u, job.threads);
  RunsAhead runs_ahead(threads);
  RunPool pool(grid, threads, job.stop);
  std::deque<std::uint64_t> outstanding;  // the runs asked for by each request not yet answered
  std::uint64_t asked = 0, lost = 0;      // their sum; runs not computed
  bool no_more = false, closed = false;
  std::vector<ComputedRun> done;
  Message m;
  for (;;) {
    const bool stopping = job.stop && job.stop();
    const std::uint64_t ahead = runs_ahead.runs();
    for (std::uint64_t have = pool.queued() + asked; !no_more && !stopping && have < ahead;) {
      const std::uint64_t want = std::min(kRunsPerBlock, ahead - have);
      link.send(0, kTagRequest, &want, 8);
      outstanding.push_back(want);
      asked += want;
      have += want;
    }
    while (link.try_receive(0, kTagRuns, m)) {
      std::uint64_t block[2] = {0, 0};
      std::memcpy(block, m.bytes.data(), std::min(m.bytes.size(), sizeof block));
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
      link.send(0, kTagRows, bytes.data(), bytes.size());
    }
    if (closed && outstanding.empty() && pool.finished()) {
      lost += pool.dropped();
      link.send(0, kTagEnd, &lost, 8);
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
  if (one_machine_sockets()) {
    uses_mpi_ = false;
    rank_ = std::atoi(env("OMPI_COMM_WORLD_RANK").c_str());
    size_ = std::atoi(env("OMPI_COMM_WORLD_SIZE").c_str());
    local_size_ = size_;
    if (size_ < 1 || rank_ < 0 || rank_ >= size_)
      throw std::runtime_error("OMPI_COMM_WORLD_RANK " + std::to_string(rank_) + " of OMPI_COMM_WORLD_SIZE " +
                               std::to_string(size_) + ": expected 0 <= rank < size");
    // The job: its PMIx namespace (the job id) under its mpirun's session directory.
    link_ = std::make_unique<LocalLink>(rank_, size_, env("PMIX_SERVER_TMPDIR") + "/" + env("PMIX_NAMESPACE"));
    return;
  }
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
  link_ = std::make_unique<MpiLink>();
}

Session::~Session() {
  link_.reset();
  if (uses_mpi_) MPI_Finalize();
}

int Session::broadcast(int value) const {
  link_->broadcast(&value, sizeof value);
  return value;
}

int Session::max_over_ranks(int value) const { return link_->max_over_ranks(value); }

SweepOutcome execute_sweep_mpi(const Grid& grid, const SweepJob& job, const Session& session) {
  const int rank = session.rank(), size = session.size();
  Link& link = session.link();
  // 1. Rank 0 opens the file (the one open-or-resume path); a failure is broadcast as an exit code.
  // A new file is created on a thread while the runs start (execute.hpp): its errors come in step 2.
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
      OtherRanks others(link, size, row_layout(grid));
      out = run_opened_sweep(grid, job, std::move(*opened), &others);
      summary[0] = out.present, summary[1] = out.written, summary[2] = out.failed;
      summary[3] = out.interrupted, summary[4] = out.complete, summary[5] = out.present_before;
    } else {
      work_for_rank_zero(link, grid, job);
    }
  } catch (const RankAbort&) {
    throw;  // rank 0 ended (the sockets): it reported why
  } catch (const std::exception& e) {
    // A failure inside the loop (creating the file, HDF5, memory, a rank lost) cannot be
    // recovered across ranks.
    std::cerr << "ptsim sweep: " << (rank == 0 ? job.output : "rank " + std::to_string(rank)) << ": " << e.what()
              << "\n";
    link.abort(dynamic_cast<const math::InputError*>(&e) ? 2 : 1);
  } catch (...) {
    link.abort(1);
  }
  link.broadcast(summary, sizeof summary);
  out.total = grid.total_runs();
  out.present = summary[0], out.written = summary[1], out.failed = summary[2];
  out.interrupted = summary[3] != 0, out.complete = summary[4] != 0, out.present_before = summary[5];
  return out;
}

#endif

}  // namespace ptsim::sweep::mpi
