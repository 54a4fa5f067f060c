// one_machine_sockets (sweep/mpi_runner.hpp): the ranks use the one-machine sockets exactly when
// Open MPI's variables say that every rank is local and name the job, unless
// PTSIM_SWEEP_TRANSPORT=mpi. send_to_pmix_server_without_delay, without MPI: on loopback sockets of
// this process it sets TCP_NODELAY on exactly the connected sockets whose peer is the address in
// PMIX_SERVER_URI* and leaves every other socket alone. The ground truth is the kernel's own
// report (getsockopt TCP_NODELAY) on each socket, not the function's return value.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "sweep/mpi_runner.hpp"

namespace {

const char* const kUriNames[] = {"PMIX_SERVER_URI41", "PMIX_SERVER_URI4", "PMIX_SERVER_URI3", "PMIX_SERVER_URI21",
                                 "PMIX_SERVER_URI2"};

// The variables a launcher may have set (those saved) are put back at the end of each test.
class SavedEnvironment : public ::testing::Test {
 protected:
  void save(const char* name) {
    const char* v = std::getenv(name);
    saved_.emplace_back(name, v ? std::string(v) : std::string("\x01"));
  }
  void TearDown() override {
    for (const auto& [name, value] : saved_) {
      if (value == "\x01")
        ::unsetenv(name.c_str());
      else
        ::setenv(name.c_str(), value.c_str(), 1);
    }
  }
  std::vector<std::pair<std::string, std::string>> saved_;
};

class PmixUriEnvironment : public SavedEnvironment {
 protected:
  void SetUp() override {
    for (const char* name : kUriNames) {
      save(name);
      ::unsetenv(name);
    }
  }
  void TearDown() override {
    SavedEnvironment::TearDown();
    for (int fd : fds_) ::close(fd);
  }
  // A listening socket on 127.0.0.1 (port chosen by the kernel); returns its port.
  int listen_on_loopback() {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    fds_.push_back(fd);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    EXPECT_EQ(::listen(fd, 4), 0);
    socklen_t n = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n);
    return ntohs(a.sin_port);
  }
  // A client socket connected to 127.0.0.1:port.
  int connect_to(int port) {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    fds_.push_back(fd);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<unsigned short>(port));
    EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    return fd;
  }
  static int nodelay(int fd) {
    int v = -1;
    socklen_t n = sizeof v;
    EXPECT_EQ(::getsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &v, &n), 0);
    return v;
  }
  std::vector<int> fds_;
};

TEST_F(PmixUriEnvironment, SetsNoDelayOnlyOnTheSocketToTheServer) {
  const int server_port = listen_on_loopback(), other_port = listen_on_loopback();
  const int to_server = connect_to(server_port), to_other = connect_to(other_port);
  ASSERT_EQ(nodelay(to_server), 0);  // Nagle is on by default (what the function is for)
  ::setenv("PMIX_SERVER_URI41", ("2186543104.0;tcp4://127.0.0.1:" + std::to_string(server_port)).c_str(), 1);
  EXPECT_EQ(ptsim::sweep::mpi::send_to_pmix_server_without_delay(), 1);
  EXPECT_NE(nodelay(to_server), 0);
  EXPECT_EQ(nodelay(to_other), 0);
}

// An older PMIx names the address in PMIX_SERVER_URI2 only, and a URI may list several addresses
// (IPv6 first here): the socket to the server is found in each case (a fresh socket each time).
TEST_F(PmixUriEnvironment, FindsTheServerUnderOlderNamesAndAmongSeveralAddresses) {
  for (const auto& [name, before] : {std::pair<const char*, std::string>{"PMIX_SERVER_URI2", "1.0;tcp4://127.0.0.1:"},
                                     {"PMIX_SERVER_URI4", "7.0;tcp6://[::1]:9;tcp4://127.0.0.1:"}}) {
    const int port = listen_on_loopback();
    const int to_server = connect_to(port);
    ::setenv(name, (before + std::to_string(port)).c_str(), 1);
    EXPECT_EQ(ptsim::sweep::mpi::send_to_pmix_server_without_delay(), 1) << name;
    EXPECT_NE(nodelay(to_server), 0) << name;
    ::unsetenv(name);
  }
}

// No launcher (no variable), an address no socket is connected to, an address it cannot read:
// nothing is set and nothing fails.
TEST_F(PmixUriEnvironment, LeavesEverySocketAloneWithoutAMatchingServer) {
  const int port = listen_on_loopback();
  const int client = connect_to(port);
  EXPECT_EQ(ptsim::sweep::mpi::send_to_pmix_server_without_delay(), 0);
  for (const std::string& uri : {"1.0;tcp4://127.0.0.1:" + std::to_string(port == 65535 ? 1 : port + 1),
                                std::string("1.0;tcp4://127.0.0.1"), std::string("1.0;tcp4://not-an-address:80"),
                                std::string("1.0;usock://tmp/x")}) {
    ::setenv("PMIX_SERVER_URI4", uri.c_str(), 1);
    EXPECT_EQ(ptsim::sweep::mpi::send_to_pmix_server_without_delay(), 0) << uri;
  }
  EXPECT_EQ(nodelay(client), 0);
}

// Two ranks on this machine, as mpirun -np 2 sets them (Open MPI 4.1).
class LauncherEnvironment : public SavedEnvironment {
 protected:
  void SetUp() override {
    for (const char* name : {"OMPI_COMM_WORLD_SIZE", "OMPI_COMM_WORLD_LOCAL_SIZE", "OMPI_COMM_WORLD_RANK",
                             "PMIX_NAMESPACE", "PMIX_SERVER_TMPDIR", "PTSIM_SWEEP_TRANSPORT"})
      save(name);
    ::setenv("OMPI_COMM_WORLD_SIZE", "2", 1);
    ::setenv("OMPI_COMM_WORLD_LOCAL_SIZE", "2", 1);
    ::setenv("OMPI_COMM_WORLD_RANK", "1", 1);
    ::setenv("PMIX_NAMESPACE", "1427505153", 1);
    ::setenv("PMIX_SERVER_TMPDIR", "/tmp/ompi.vm.0/pid.14824", 1);
    ::unsetenv("PTSIM_SWEEP_TRANSPORT");
  }
};

TEST_F(LauncherEnvironment, SocketsExactlyWhenEveryRankIsLocalAndTheJobIsNamed) {
  EXPECT_TRUE(ptsim::sweep::mpi::one_machine_sockets());
  ::setenv("PTSIM_SWEEP_TRANSPORT", "mpi", 1);  // asked for MPI
  EXPECT_FALSE(ptsim::sweep::mpi::one_machine_sockets());
  ::setenv("PTSIM_SWEEP_TRANSPORT", "sockets", 1);  // anything else: the default
  EXPECT_TRUE(ptsim::sweep::mpi::one_machine_sockets());
  ::setenv("OMPI_COMM_WORLD_LOCAL_SIZE", "1", 1);  // two machines, one rank each
  EXPECT_FALSE(ptsim::sweep::mpi::one_machine_sockets());
  ::setenv("OMPI_COMM_WORLD_LOCAL_SIZE", "2", 1);
  for (const char* name : {"OMPI_COMM_WORLD_RANK", "PMIX_NAMESPACE", "PMIX_SERVER_TMPDIR", "OMPI_COMM_WORLD_SIZE"}) {
    const std::string v = std::getenv(name);
    ::unsetenv(name);  // another launcher (MPICH's hydra, srun: PMI_*), or not enough to name the job
    EXPECT_FALSE(ptsim::sweep::mpi::one_machine_sockets()) << name;
    ::setenv(name, v.c_str(), 1);
  }
}

}  // namespace
