// `mpirun -np 2 ptsim sweep` (built with PTSIM_WITH_MPI) writes the table a single process
// writes, bitwise, in the same row order (rank 0 writes in unit order), with the runs shared in
// blocks between the ranks: with small chunks and with one chunk larger than the sweep, 1 and 2
// threads per rank, and with 1 and 3 ranks, on runs of uneven cost (initial states up to ||x0|| = 3 under noise); it
// completes a partial file with --resume to the one-thread table, also one it was killed (SIGTERM
// to mpirun) in the middle of; all of it over both carriers of the ranks' messages, the
// one-machine sockets (the default here) and MPI (PTSIM_SWEEP_TRANSPORT=mpi); on one machine MPI
// is not initialised by default; and when it is, ptsim makes Open MPI's pml ob1 and PMIx's hash
// store the defaults without overriding a choice the user made.
// Built and registered only with PTSIM_WITH_MPI (tests/cli/CMakeLists.txt).
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "io/sweep_file.hpp"
#include "run_process.hpp"
#include "sweep/runner.hpp"

using ptsim::testing::kExe;

namespace {

// As root OpenMPI needs the two variables; shared memory and loopback only (no network).
const std::string kMpirun = std::string("OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 ") +
                            PTSIM_MPIEXEC + " -np 2 --oversubscribe --mca btl self,vader,tcp " +
                            "--mca btl_tcp_if_include lo --mca oob_tcp_if_include lo ";
// The ranks' messages over MPI even on one machine (mpi_runner.hpp).
const std::string kOverMpi = "-x PTSIM_SWEEP_TRANSPORT=mpi ";
// The two carriers: the default (sockets on one machine) and MPI.
const std::string kCarriers[] = {"", kOverMpi};

// `mpirun -np 2 ... --resume` over a carrier completes `out` (`before` of `total` rows present) to
// the rows of the one-thread sweep `clean`, bitwise, with /cells (statistics included) equal to
// it by h5diff. Rows are compared by index: an interrupted sweep writes the complete chunks after
// an incomplete one too, and the resume appends the missing runs after them.
void expect_resumed_to_clean(const std::string& carrier, const std::string& yaml, const std::string& out,
                             const std::string& clean, std::uint64_t total, std::uint64_t before) {
  const auto r = ptsim::testing::run_process(kMpirun + carrier + kExe + " sweep " + yaml + " -o " + out + " --resume --threads 1");
  ASSERT_EQ(r.exit_code, 0) << carrier << r.out << r.err;
  EXPECT_THAT(r.out, ::testing::HasSubstr("wrote " + out + " (" + std::to_string(total) + " runs in 4 cells, " +
                                          std::to_string(total - before) + " resumed)"));
  const auto a = ptsim::io::SweepFile::open(clean, false).read_rows(0, total);
  const auto f = ptsim::io::SweepFile::open(out, false);
  ASSERT_EQ(f.rows(), total) << carrier;
  auto b = f.read_rows(0, total);
  std::sort(b.begin(), b.end(), [](const auto& x, const auto& y) { return x.index < y.index; });
  for (std::size_t k = 0; k < total; ++k) EXPECT_EQ(ptsim::sweep::row_difference(a[k], b[k]), "") << carrier << "row " << k;
  const auto d = ptsim::testing::run_process("h5diff -r " + clean + " " + out + " /cells");
  EXPECT_EQ(d.exit_code, 0) << carrier << d.out << d.err;
}

// 4 cells (ct, fxt x noise 0, 1e-3) of runs_per_cell runs of uneven cost.
void write_uneven_scenario(const std::string& yaml, int runs_per_cell) {
  std::ofstream(yaml)
      << "plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\nT: 1.0\n"
         "design:\n  K0: [[1, 0]]\n  Gd: [[2, 0], [0, 1]]\n  X: [[1, -2], [-2, 5.5]]\n  K: [[-5.5, -3]]\n"
         "initial_states:\n  - [0.2, 0]\nhorizon: 1.5\nintegrator:\n  rtol: 1.0e-8\n"
         "noise:\n  kind: random\n  amplitude: 0.001\n  period: 0.01\n"
         "sweep:\n  runs_per_cell: " << runs_per_cell << "\n  seed: 11\n"
         "  initial_state:\n    magnitude: {kind: log_uniform, min: 1.0e-2, max: 3.0}\n  grid:\n    controller: [ct, fxt]\n"
         "    noise_amplitude: [0, 1.0e-3]\n";
}

TEST(SweepMpi, TwoRanksOnLoopbackEqualOneThreadBitwise) {
  const std::string base = "/tmp/ptsim_sweep_mpi_" + std::to_string(::getpid());
  const std::string yaml = base + ".yaml", one = base + "_1.h5", two = base + "_2.h5";
  write_uneven_scenario(yaml, 6);
  ASSERT_EQ(ptsim::testing::run_process(kExe + " sweep " + yaml + " -o " + one + " -q --threads 1").exit_code, 0);
  const auto a = ptsim::io::SweepFile::open(one, false).read_rows(0, 24);
  for (const std::string& carrier : kCarriers) {
  const std::string mpirun = kMpirun + carrier;
  for (const std::string options : {"--threads 1 --chunk-size 5", "--threads 2 --chunk-size 1000"}) {
    std::remove(two.c_str());
    const auto r = ptsim::testing::run_process(mpirun + kExe + " sweep " + yaml + " -o " + two + " " + options);
    ASSERT_EQ(r.exit_code, 0) << carrier << options << ": " << r.out << r.err;
    EXPECT_THAT(r.out, ::testing::HasSubstr("wrote " + two + " (24 runs in 4 cells)"));
    const auto f = ptsim::io::SweepFile::open(two, false);
    ASSERT_EQ(f.rows(), 24u) << options;
    const auto b = f.read_rows(0, 24);
    for (std::size_t k = 0; k < 24; ++k) EXPECT_EQ(ptsim::sweep::row_difference(a[k], b[k]), "") << carrier << options << ", row " << k;
  }
  // One rank (rank 0 alone: no remote worker) and three (two asking at once) write it as well.
  for (const std::string np : {"1", "3"}) {
    std::remove(two.c_str());
    std::string ranks = mpirun;
    ranks.replace(ranks.find(" -np 2 "), 7, " -np " + np + " ");
    const auto r = ptsim::testing::run_process(ranks + kExe + " sweep " + yaml + " -o " + two + " --threads 1 --chunk-size 5");
    ASSERT_EQ(r.exit_code, 0) << carrier << np << " ranks: " << r.out << r.err;
    const auto f = ptsim::io::SweepFile::open(two, false);
    ASSERT_EQ(f.rows(), 24u) << np << " ranks";
    const auto b = f.read_rows(0, 24);
    for (std::size_t k = 0; k < 24; ++k) EXPECT_EQ(ptsim::sweep::row_difference(a[k], b[k]), "") << carrier << np << " ranks, row " << k;
  }
  }
  std::remove(yaml.c_str());
  std::remove(one.c_str());
  std::remove(two.c_str());
}

// A sweep stopped part-way by a file-size limit (as output_safety_test.cpp's failed write: each
// chunk reserves room before it is written, beyond the clean file's size for so small a file, so
// the limit grows from that size until some rows are written, 8 of 120 at +112 KiB when this was
// written) is completed by `mpirun -np 2 ... --resume`: every run once, the rows bitwise the
// one-thread sweep's, /cells (statistics included) equal to it by h5diff.
TEST(SweepMpi, TwoRanksResumeAPartialFileToTheOneThreadTable) {
  const std::string base = "/tmp/ptsim_sweep_mpi_resume_" + std::to_string(::getpid());
  const std::string yaml = base + ".yaml", clean = base + "_clean.h5", out = base + "_out.h5";
  write_uneven_scenario(yaml, 30);
  ASSERT_EQ(ptsim::testing::run_process(kExe + " sweep " + yaml + " -o " + clean + " -q -j 1 --chunk-size 4").exit_code, 0);
  std::uint64_t before = 0;
  for (auto limit_kib = std::filesystem::file_size(clean) / 1024; before == 0 && limit_kib < 4096; limit_kib += 32) {
    std::remove(out.c_str());
    const auto partial = ptsim::testing::run_process(
        "bash -c \"trap '' XFSZ; ulimit -f " + std::to_string(limit_kib) + "; exec " + kExe + " sweep " + yaml +
        " -o " + out + " -q -j 1 --chunk-size 4\"");
    ASSERT_EQ(partial.exit_code, 1) << limit_kib << " KiB: " << partial.err;
    before = ptsim::io::SweepFile::open(out, false).rows();
  }
  ASSERT_GT(before, 0u);
  ASSERT_LT(before, 120u);  // a partial file indeed
  const std::string partial = base + "_partial.h5";
  std::filesystem::copy_file(out, partial, std::filesystem::copy_options::overwrite_existing);
  for (const std::string& carrier : kCarriers) {
    std::filesystem::copy_file(partial, out, std::filesystem::copy_options::overwrite_existing);
    expect_resumed_to_clean(carrier, yaml, out, clean, 120, before);
  }
  std::remove(partial.c_str());
  std::remove(yaml.c_str());
  std::remove(clean.c_str());
  std::remove(out.c_str());
}

// A sweep killed in the middle (SIGTERM to mpirun, which forwards it to every rank) keeps its
// completed chunks, exits 1, and `mpirun -np 2 ... --resume` completes it to the rows of the
// one-thread sweep, bitwise, with /cells (statistics included) equal to it by h5diff: over both
// carriers. When to kill: the sweep (1,000 uneven runs, ~1.5 s on 2 ranks) writes its first chunk
// within ~0.1 s of the start, so a kill at 0.5 s lands mid-way unless the machine is very busy;
// the delay is then bisected between one that came too early (no rows) and one too late (the
// sweep finished), so a slow or fast machine only costs attempts (the earlier 200-run version,
// whose window was ~0.3 s, ran out of its 16 multiplicative attempts under a loaded ctest -j2).
TEST(SweepMpi, TwoRanksKilledThenResumedEqualOneThreadBitwise) {
  const std::string base = "/tmp/ptsim_sweep_mpi_kill_" + std::to_string(::getpid());
  const std::string yaml = base + ".yaml", clean = base + "_clean.h5", out = base + "_out.h5";
  constexpr std::uint64_t kRows = 1000;
  write_uneven_scenario(yaml, kRows / 4);
  const std::string options = " -q --threads 1 --chunk-size 4";
  ASSERT_EQ(ptsim::testing::run_process(kExe + " sweep " + yaml + " -o " + clean + options).exit_code, 0);
  for (const std::string& carrier : kCarriers) {
    std::uint64_t before = 0;
    double early = 0, late = 0, delay = 0.5;  // late == 0: no delay found too late yet
    for (int attempt = 0; attempt < 16 && (before == 0 || before == kRows); ++attempt) {
      std::remove(out.c_str());
      const auto killed = ptsim::testing::run_process(
          "bash -c '" + kMpirun + carrier + kExe + " sweep " + yaml + " -o " + out + options +
          " & p=$!; sleep " + std::to_string(delay) + "; kill -TERM $p; wait $p'");
      before = std::filesystem::exists(out) ? ptsim::io::SweepFile::open(out, false).rows() : 0;
      if (before == kRows || killed.exit_code == 0) {
        before = kRows;  // the kill came after the last chunk
        late = delay;
      } else {
        ASSERT_EQ(killed.exit_code, 1) << carrier << delay << " s: " << killed.err;
        if (before == 0) early = delay;  // before the first chunk
      }
      delay = late > 0 ? 0.5 * (early + late) : 2 * delay;
    }
    ASSERT_GT(before, 0u) << carrier;
    ASSERT_LT(before, kRows) << carrier;  // a partial file indeed
    ASSERT_EQ(before % 4, 0u) << carrier;  // whole chunks only
    expect_resumed_to_clean(carrier, yaml, out, clean, kRows, before);
  }
  std::remove(yaml.c_str());
  std::remove(clean.c_str());
  std::remove(out.c_str());
}

// On one machine the ranks talk over sockets and MPI is never initialised: Open MPI's own
// selection log (pml_base_verbose, written by MPI_Init) is empty; with PTSIM_SWEEP_TRANSPORT=mpi
// MPI_Init runs and writes it.
TEST(SweepMpi, OneMachineRanksDoNotInitialiseMpiUnlessAsked) {
  const std::string base = "/tmp/ptsim_sweep_mpi_carrier_" + std::to_string(::getpid());
  const std::string yaml = base + ".yaml", out = base + ".h5";
  write_uneven_scenario(yaml, 2);
  const std::string sweep = kExe + " sweep " + yaml + " -o " + out + " -q --force --threads 1";
  const auto by_default = ptsim::testing::run_process(kMpirun + "--mca pml_base_verbose 10 " + sweep);
  ASSERT_EQ(by_default.exit_code, 0) << by_default.err;
  EXPECT_THAT(by_default.err, ::testing::Not(::testing::HasSubstr("select: component")));
  EXPECT_EQ(ptsim::io::SweepFile::open(out, false).rows(), 8u);
  const auto over_mpi = ptsim::testing::run_process(kMpirun + kOverMpi + "--mca pml_base_verbose 10 " + sweep);
  ASSERT_EQ(over_mpi.exit_code, 0) << over_mpi.err;
  EXPECT_THAT(over_mpi.err, ::testing::HasSubstr("select: component ob1 selected"));
  std::remove(yaml.c_str());
  std::remove(out.c_str());
}

// When the ranks use MPI on one machine (PTSIM_SWEEP_TRANSPORT=mpi), ptsim makes pml ob1 Open
// MPI's default (mpi_runner.cpp): Open MPI then does not
// even load the other point-to-point layers, as its own selection log says (pml_base_verbose:
// without the default it loads cm and ucx and probes them); a pml given on the command line
// (here "^ucx": any but UCX) is kept, and Open MPI loads cm again.
TEST(SweepMpi, OneMachineDefaultsToPmlOb1UnlessAPmlIsChosen) {
  const std::string base = "/tmp/ptsim_sweep_mpi_pml_" + std::to_string(::getpid());
  const std::string yaml = base + ".yaml", out = base + ".h5";
  write_uneven_scenario(yaml, 1);
  const std::string sweep = kExe + " sweep " + yaml + " -o " + out + " -q --force --threads 1";
  const auto by_default = ptsim::testing::run_process(kMpirun + kOverMpi + "--mca pml_base_verbose 10 " + sweep);
  ASSERT_EQ(by_default.exit_code, 0) << by_default.err;
  EXPECT_THAT(by_default.err, ::testing::HasSubstr("select: component ob1 selected"));
  EXPECT_THAT(by_default.err, ::testing::Not(::testing::HasSubstr("found loaded component cm")));
  const auto chosen = ptsim::testing::run_process(kMpirun + kOverMpi + "--mca pml_base_verbose 10 --mca pml ^ucx " + sweep);
  ASSERT_EQ(chosen.exit_code, 0) << chosen.err;
  EXPECT_THAT(chosen.err, ::testing::HasSubstr("found loaded component cm"));
  std::remove(yaml.c_str());
  std::remove(out.c_str());
}

// Likewise PMIx's hash store (gds) is the default on one machine with MPI (mpi_runner.cpp: mpirun then
// never creates the shared-memory store): PMIx's own selection log on each rank lists hash as
// the only candidate; a gds the user gives the ranks (`-x PMIX_MCA_gds=ds21,hash`) is kept, and
// the log lists ds21 again.
TEST(SweepMpi, OneMachineDefaultsToPmixHashStoreUnlessOneIsChosen) {
  const std::string base = "/tmp/ptsim_sweep_mpi_gds_" + std::to_string(::getpid());
  const std::string yaml = base + ".yaml", out = base + ".h5";
  write_uneven_scenario(yaml, 1);
  const std::string sweep = kExe + " sweep " + yaml + " -o " + out + " -q --force --threads 1";
  const std::string verbose = "-x PMIX_MCA_gds_base_verbose=10 ";
  const auto by_default = ptsim::testing::run_process(kMpirun + kOverMpi + verbose + sweep);
  ASSERT_EQ(by_default.exit_code, 0) << by_default.err;
  EXPECT_THAT(by_default.err, ::testing::HasSubstr("Querying component [hash]"));
  EXPECT_THAT(by_default.err, ::testing::Not(::testing::HasSubstr("Querying component [ds21]")));
  const auto chosen = ptsim::testing::run_process(kMpirun + kOverMpi + verbose + "-x PMIX_MCA_gds=ds21,hash " + sweep);
  ASSERT_EQ(chosen.exit_code, 0) << chosen.err;
  EXPECT_THAT(chosen.err, ::testing::HasSubstr("Querying component [ds21]"));
  std::remove(yaml.c_str());
  std::remove(out.c_str());
}

}  // namespace
