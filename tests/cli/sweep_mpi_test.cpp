// `mpirun -np 2 ptsim sweep` (built with PTSIM_WITH_MPI) writes the table a single process
// writes, bitwise, in the same row order (rank 0 writes in unit order), with the runs shared in
// blocks between the ranks: with small chunks and with one chunk larger than the sweep, 1 and 2
// threads per rank, on runs of uneven cost (initial states up to ||x0|| = 3 under noise).
// Built and registered only with PTSIM_WITH_MPI (tests/cli/CMakeLists.txt).
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>

#include "io/sweep_file.hpp"
#include "run_process.hpp"
#include "sweep/runner.hpp"

namespace {

const std::string kExe = PTSIM_EXE;

TEST(SweepMpi, TwoRanksOnLoopbackEqualOneThreadBitwise) {
  const std::string base = "/tmp/ptsim_sweep_mpi_" + std::to_string(::getpid());
  const std::string yaml = base + ".yaml", one = base + "_1.h5", two = base + "_2.h5";
  std::ofstream(yaml)
      << "plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\nT: 1.0\n"
         "design:\n  K0: [[1, 0]]\n  Gd: [[2, 0], [0, 1]]\n  X: [[1, -2], [-2, 5.5]]\n  K: [[-5.5, -3]]\n"
         "initial_states:\n  - [0.2, 0]\nhorizon: 1.5\nintegrator:\n  rtol: 1.0e-8\n"
         "noise:\n  kind: random\n  amplitude: 0.001\n  period: 0.01\n"
         "sweep:\n  runs_per_cell: 6\n  seed: 11\n"
         "  initial_state:\n    magnitude: {kind: log_uniform, min: 1.0e-2, max: 3.0}\n  grid:\n    controller: [ct, fxt]\n"
         "    noise_amplitude: [0, 1.0e-3]\n";
  ASSERT_EQ(ptsim::testing::run_process(kExe + " sweep " + yaml + " -o " + one + " -q --threads 1").exit_code, 0);
  // As root OpenMPI needs the two variables; shared memory and loopback only (no network).
  const std::string mpirun = std::string("OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 ") +
                             PTSIM_MPIEXEC + " -np 2 --oversubscribe --mca btl self,vader,tcp " +
                             "--mca btl_tcp_if_include lo --mca oob_tcp_if_include lo ";
  const auto a = ptsim::io::SweepFile::open(one, false).read_rows(0, 24);
  for (const std::string options : {"--threads 1 --chunk-size 5", "--threads 2 --chunk-size 1000"}) {
    std::remove(two.c_str());
    const auto r = ptsim::testing::run_process(mpirun + kExe + " sweep " + yaml + " -o " + two + " " + options);
    ASSERT_EQ(r.exit_code, 0) << options << ": " << r.out << r.err;
    EXPECT_THAT(r.out, ::testing::HasSubstr("wrote " + two + " (24 runs in 4 cells)"));
    const auto f = ptsim::io::SweepFile::open(two, false);
    ASSERT_EQ(f.rows(), 24u) << options;
    const auto b = f.read_rows(0, 24);
    for (std::size_t k = 0; k < 24; ++k) EXPECT_EQ(ptsim::sweep::row_difference(a[k], b[k]), "") << options << ", row " << k;
  }
  std::remove(yaml.c_str());
  std::remove(one.c_str());
  std::remove(two.c_str());
}

}  // namespace
