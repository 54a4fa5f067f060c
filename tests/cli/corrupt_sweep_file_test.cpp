// Corrupt sweep files never crash a command: 200 seeded single-byte corruptions (a random byte of
// the file XORed with a random nonzero value) of a small complete sweep file, each given to
// `ptsim replay` and `ptsim sweep --resume`, and every 10th to `ptsim plot` (a plot starts Python
// with matplotlib, about 2 s: 200 of them would take the test past CI's budget; the sanitizer
// suite plots the first only, see kPlotEvery). Every process must exit normally
// with 0, 1 or 2 (a corruption may hit unused bytes, or data that reads as other numbers), and
// say why on stderr whenever it does not exit 0. A segfault or an abort in HDF5 shows up as a
// death by signal, the failure this test exists for.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "run_process.hpp"

using ptsim::testing::kExe;
using ptsim::testing::run_process;
using ptsim::testing::slurp;

namespace {

// Corruptions tried: enough to reach the superblock, object headers, B-trees, heaps, attributes
// and chunks of a 40-row file (about 30 kB) many times over, few enough for CI (a minute in
// Release). The Debug + ASan build of the sanitizer suite runs the first 40 of the same seeded
// corruptions (PTSIM_CORRUPTIONS): there each command costs ~6x more (327 s for all 200), and its
// point is memory errors in our readers, which the Release suite's 200 do not look for.
#ifndef PTSIM_CORRUPTIONS
#define PTSIM_CORRUPTIONS 200
#endif
constexpr int kCorruptions = PTSIM_CORRUPTIONS;
// `ptsim plot` hands the file to Python (tools/ptsim_plot.py, h5py): the corrupt bytes reach no
// code of ours, only the spawn and the report of the child's exit. The Release suite plots every
// 10th corruption (h5py and the script on 20 corrupt files); the sanitizer suite, whose
// instrumentation Python does not see, plots the first only (PTSIM_PLOT_EVERY): the C++ path is
// the same for each file, and each plot is ~2 s of an uninstrumented interpreter.
#ifndef PTSIM_PLOT_EVERY
#define PTSIM_PLOT_EVERY 10
#endif
constexpr int kPlotEvery = PTSIM_PLOT_EVERY;

TEST(CorruptSweepFile, NoCommandCrashesOnAnySeededByteFlip) {
  const std::string dir = "/tmp/ptsim_corrupt_" + std::to_string(::getpid());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string scenario = dir + "/s.yaml", base = dir + "/base.h5", bad = dir + "/bad.h5";
  std::ofstream(scenario)
      << "plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\nT: 1.0\n"
         "design:\n  K0: [[1, 0]]\n  Gd: [[2, 0], [0, 1]]\n  X: [[1, -2], [-2, 5.5]]\n  K: [[-5.5, -3]]\n"
         "initial_states:\n  - [0.2, 0]\nhorizon: 1.5\nintegrator:\n  rtol: 1.0e-8\n"
         "output:\n  epsilons: [0.1]\n"
         "sweep:\n  runs_per_cell: 20\n  seed: 3\n"
         "  initial_state:\n    magnitude: {kind: log_uniform, min: 1.0e-2, max: 1.0}\n"
         "  grid:\n    controller: [ct, fxt]\n";
  ASSERT_EQ(run_process(kExe + " sweep " + scenario + " -o " + base + " -q -j 1 --chunk-size 8")
                .exit_code, 0);
  const std::string original = slurp(base);
  ASSERT_GT(original.size(), 1000u);

  int nonzero = 0, commands_run = 0;
  for (int k = 0; k < kCorruptions; ++k) {
    std::mt19937_64 rng(static_cast<std::uint64_t>(k));
    std::string bytes = original;
    const std::size_t at = rng() % bytes.size();
    bytes[at] = static_cast<char>(bytes[at] ^ static_cast<char>(1 + rng() % 255));
    const std::string where = "corruption " + std::to_string(k) + " (byte " + std::to_string(at) + ")";
    std::vector<std::string> commands = {
        kExe + " replay " + bad + " --run 5 -o " + dir + "/replay.h5 --force -q",
        kExe + " sweep " + scenario + " -o " + bad + " --resume -q -j 1",
    };
    if (k % kPlotEvery == 0) commands.push_back(kExe + " plot " + bad + " -o " + dir + "/plots");
    for (const auto& command : commands) {
      std::ofstream(bad, std::ios::binary) << bytes;  // resume may change the file: a fresh copy
      const auto r = run_process(command);
      ++commands_run;
      EXPECT_TRUE(r.exit_code >= 0 && r.exit_code <= 2)
          << where << ": " << command << " exited " << r.exit_code << "\n" << r.err;
      // `ptsim plot` reports a crash of its Python child as exit 1 "killed by signal N".
      EXPECT_THAT(r.err, ::testing::Not(::testing::HasSubstr("killed by signal"))) << where;
      if (r.exit_code != 0) {
        ++nonzero;
        EXPECT_FALSE(r.err.empty()) << where << ": " << command << " failed without a message";
      }
    }
  }
  // Many flips hit data the commands read: a test whose corruptions are all harmless proves
  // nothing, so at least a tenth of the corruptions must make some command fail (measured: 53
  // of the 420 commands exit nonzero; corruption 163 crashed HDF5 in H5HG_read before the
  // fatal-signal report of cli/fatal_signal.hpp).
  std::printf("%d of %d commands exited nonzero\n", nonzero, commands_run);
  EXPECT_GT(nonzero, kCorruptions / 10);
  std::filesystem::remove_all(dir);
}

}  // namespace
