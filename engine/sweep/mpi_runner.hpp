#pragma once
// A sweep across MPI ranks (built with PTSIM_WITH_MPI; `mpirun -np K ptsim sweep ...`).
//
// Rank 0 creates (or, with --resume, opens and checks) the file and runs run_units with the
// other ranks as RemoteWorkers (runner.hpp): it hands out the runs in index order, in blocks of
// at most kRunsPerBlock consecutive runs, to whichever rank asks (a rank asks while it holds
// fewer runs than RunsAhead: ~5 ms of work per thread), computes blocks itself with its own
// threads, and writes every unit in unit order as its rows arrive -- the file a single process
// writes, bitwise:
// rows depend only on the run index (the same build on every rank; designs computed by CSDP on
// each rank from the same input). Rows travel packed as in the file (io::RowLayout), with their
// messages and their cost for the progress estimate. Only the main thread of each rank sends or
// receives (MPI: MPI_THREAD_FUNNELED).
//
// The messages travel over MPI, or -- when Open MPI's mpirun started every rank on one machine --
// over Unix-domain sockets between the ranks, with MPI never initialised: on this 2-core machine
// MPI_Init and MPI_Finalize (with mpirun's PMIx work for them) cost a minimal two-rank program
// 73 ms of wall and 57 ms of CPU (0.125 against 0.052 s, 2026-12-24), a tenth of a 0.7 s sweep,
// and shared memory between the ranks buys nothing for the few small messages of a sweep (one
// request, one block and one row message per ~5 ms of work per thread). The same protocol and
// the same rows either way; PTSIM_SWEEP_TRANSPORT=mpi in the ranks' environment (`mpirun -x`)
// keeps MPI on one machine (mpi_runner.cpp).
//
// A stop signal on a rank stops that rank (mpirun forwards SIGINT/SIGTERM to every rank): its
// runs in progress end (RunSimulator::set_stop, dropped), it computes no new run and tells rank
// 0 how many runs it was given and did not complete, and rank 0
// then hands out no more; rank 0 still writes every complete unit. Rank 0 writes the statistics
// and broadcasts the outcome, so every rank exits with the same code.

#include <memory>

#include "sweep/execute.hpp"

namespace ptsim::sweep::mpi {

// True when built with MPI (PTSIM_WITH_MPI).
bool available();
// True when this process was started by an MPI launcher (OpenMPI's OMPI_COMM_WORLD_SIZE, or
// PMI_SIZE / PMIX_RANK) -- without one, ptsim sweep does not initialise MPI at all.
bool launched_by_mpirun();

// The ranks' message carrier (MPI or the one-machine sockets; mpi_runner.cpp).
class Link;

// The ranks' session: MPI_Init_thread (FUNNELED) ... MPI_Finalize, or on one machine the
// sockets to rank 0 (above). Only one per process.
class Session {
 public:
  Session();
  ~Session();
  Link& link() const { return *link_; }
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }
  // The ranks on this rank's machine (MPI_COMM_TYPE_SHARED), this one included: the default
  // thread count per rank divides the machine's cores between them.
  int local_size() const { return local_size_; }
  // Every rank gets rank 0's value.
  int broadcast(int value) const;
  // The largest value over the ranks, on every rank.
  int max_over_ranks(int value) const;

 private:
  int rank_ = 0, size_ = 1, local_size_ = 1;
  bool uses_mpi_ = true;  // false: the one-machine sockets
  std::unique_ptr<Link> link_;
};

// True when the ranks of this launch talk over the one-machine sockets: Open MPI's mpirun started
// every rank on this machine (OMPI_COMM_WORLD_LOCAL_SIZE equal to OMPI_COMM_WORLD_SIZE, the job's
// PMIx namespace and session directory known: PMIX_NAMESPACE, PMIX_SERVER_TMPDIR) and
// PTSIM_SWEEP_TRANSPORT is not "mpi". Needs no MPI.
bool one_machine_sockets();

// On one machine (every rank local), Session makes Open MPI's pml ob1 and PMIx's hash store
// (gds) the defaults unless chosen (mpi_runner.cpp: probing the other pmls costs 0.2 s of
// MPI_Init per rank, the shared-memory store 24 ms of mpirun's CPU time). Once MPI is up it
// turns off Nagle's algorithm on the rank's socket to its PMIx server (mpirun), which otherwise
// holds MPI_Finalize's messages back for the server's 40 ms delayed ACK (mpi_runner.cpp).

// The PMIx server's TCP address as the launcher tells it to the rank (PMIX_SERVER_URI41, ..._4,
// _3, _21, _2: "<namespace>.<rank>;tcp4://127.0.0.1:44491", tcp6://[::1]:port, or several), and sets
// TCP_NODELAY on every connected TCP socket of this process whose peer is that address. Returns
// how many sockets it set; 0 without such a variable or socket (a launcher other than PMIx).
// Needs no MPI (tested without it).
int send_to_pmix_server_without_delay();

// Rank 0 failed before or while running (its exception was reported there): the other ranks
// end with this exit code.
struct RankAbort {
  int exit_code;
};

// The sweep across the session's ranks (see above). On rank 0 as execute_sweep (throws the
// same errors, after telling the other ranks, which throw RankAbort); on the other ranks the
// outcome's counts are rank 0's.
SweepOutcome execute_sweep_mpi(const Grid& grid, const SweepJob& job, const Session& session);

}  // namespace ptsim::sweep::mpi
