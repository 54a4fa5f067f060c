// Outputs are never destroyed by accident, a failed write keeps what was finished, and the
// command line refuses what it cannot do, all as real `ptsim` processes:
//  * -o equal to an input, or onto an existing file without --force: exit 2, the file untouched;
//    a second writer of a file being written is refused even with --force (HDF5's lock);
//  * a write that fails (the file-size limit of `ulimit -f`, the same errno path as a full disk)
//    exits 1 with the errno text, /runs rows_written names only rows on disk, and --resume then
//    completes the sweep to a table identical to an uninterrupted sweep (the ground truth);
//  * failed runs report NaN, not 0, for what they did not reach;
//  * input size and device files, --chunk-size, SIGTERM during the set-up, CLI parse errors.
// Timing: no test sleeps to wait for a state; a child is stopped (SIGSTOP) or blocked on a FIFO
// at a known point instead.
#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "io/sweep_file.hpp"
#include "run_process.hpp"

using ptsim::testing::kExe;
using ptsim::testing::run_process;
using ptsim::testing::slurp;
using ::testing::HasSubstr;
using ::testing::Not;

namespace {

// Every test works in its own directory (so that leftover temporary files can be counted).
class OutputSafety : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = "/tmp/ptsim_output_safety_" + std::to_string(::getpid()) + "_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return dir_ + "/" + name; }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path(name)) << text;
    return path(name);
  }
  // Files in the directory whose name marks a temporary output (".<name>.<pid>.tmp").
  std::size_t temporary_files() const {
    std::size_t n = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir_)) {
      const std::string name = e.path().filename().string();
      if (name.size() > 4 && name[0] == '.' && name.substr(name.size() - 4) == ".tmp") ++n;
    }
    return n;
  }
  std::string dir_;
};

const char* const kRunScenario =
    "plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\ninitial_states:\n  - [0.2, 0]\n";

// A quick sweep: the paper's oscillator and gains, rtol 1e-8, 2 controllers x runs_per_cell.
std::string sweep_scenario(int runs_per_cell, const std::string& extra_top = "") {
  return "plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\nT: 1.0\n"
         "design:\n  K0: [[1, 0]]\n  Gd: [[2, 0], [0, 1]]\n  X: [[1, -2], [-2, 5.5]]\n  K: [[-5.5, -3]]\n"
         "initial_states:\n  - [0.2, 0]\nhorizon: 1.5\nintegrator:\n  rtol: 1.0e-8\n" + extra_top +
         "sweep:\n  runs_per_cell: " + std::to_string(runs_per_cell) +
         "\n  seed: 3\n  initial_state:\n    magnitude: {kind: log_uniform, min: 1.0e-2, max: 1.0}\n"
         "  grid:\n    controller: [ct, fxt]\n";
}

std::vector<ptsim::io::SweepRow> sorted_rows(const std::string& file) {
  const auto f = ptsim::io::SweepFile::open(file, false);
  auto rows = f.read_rows(0, f.rows());
  std::sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.index < b.index; });
  return rows;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// -o onto the scenario itself: refused even with --force, and the scenario is unchanged.
TEST_F(OutputSafety, OutputEqualToTheInputIsRefusedEvenWithForce) {
  const std::string scenario = write("s.yaml", kRunScenario);
  for (const std::string& out : {scenario, dir_ + "/./s.yaml", dir_ + "/../" +
                                std::filesystem::path(dir_).filename().string() + "/s.yaml"}) {
    for (const char* force : {"", " --force"}) {
      const auto r = run_process(kExe + " run " + scenario + " -o " + out + force);
      EXPECT_EQ(r.exit_code, 2) << out << force << "\n" << r.err;
      EXPECT_THAT(r.err, HasSubstr("the output is the input file")) << out << force;
      EXPECT_EQ(slurp(scenario), kRunScenario);
    }
  }
  // A hard link is the same file too.
  ASSERT_EQ(::link(scenario.c_str(), path("link.yaml").c_str()), 0);
  const auto r = run_process(kExe + " run " + scenario + " -o " + path("link.yaml") + " --force");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(slurp(scenario), kRunScenario);
}

// An existing output (here a text file) is kept unless --force; with --force it becomes a run
// file; no temporary file is left behind either way.
TEST_F(OutputSafety, ExistingOutputNeedsForce) {
  const std::string scenario = write("s.yaml", kRunScenario);
  const std::string out = write("notes.txt", "precious\n");
  auto r = run_process(kExe + " run " + scenario + " -o " + out + " -q");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr(out + ": exists (refusing to overwrite it; pass --force"));
  EXPECT_EQ(slurp(out), "precious\n");
  r = run_process(kExe + " run " + scenario + " -o " + out + " -q --force");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const auto dump = run_process("h5dump -a /format " + out);
  EXPECT_THAT(dump.out, HasSubstr("ptsim run file"));
  EXPECT_EQ(temporary_files(), 0u);
}

// replay S.h5 --run 0 -o S.h5 used to replace the sweep with a 1-run file; a partial sweep is not
// overwritten by a new sweep without --resume.
TEST_F(OutputSafety, ReplayAndSweepDoNotOverwriteTheSweepFile) {
  const std::string scenario = write("s.yaml", sweep_scenario(3));
  const std::string sweep = path("sweep.h5");
  ASSERT_EQ(run_process(kExe + " sweep " + scenario + " -o " + sweep + " -q -j 1").exit_code, 0);
  const std::string before = slurp(sweep);
  for (const char* force : {"", " --force"}) {
    const auto r = run_process(kExe + " replay " + sweep + " --run 0 -o " + sweep + force);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_THAT(r.err, HasSubstr("the output is the input file"));
  }
  auto r = run_process(kExe + " sweep " + scenario + " -o " + sweep + " -q");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("exists (refusing to overwrite it; pass --force"));
  r = run_process(kExe + " sweep " + scenario + " -o " + sweep + " --force --resume");
  EXPECT_EQ(r.exit_code, 2) << r.err;  // CLI11: --resume excludes --force
  EXPECT_EQ(slurp(sweep), before);
  r = run_process(kExe + " sweep " + scenario + " -o " + scenario + " --resume");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("the output is the input file"));
  EXPECT_EQ(temporary_files(), 0u);
}

// A second writer of a file that a first `ptsim run` is writing: refused without --force (it
// exists) and with --force (open for writing by another process); the first run, stopped with
// SIGSTOP while the second tries (no race), then finishes its file, which stays readable.
TEST_F(OutputSafety, SecondWriterCannotDestroyAFileBeingWritten) {
  std::string text = "plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\n"
                     "noise:\n  kind: random\n  amplitude: 0.01\n  period: 0.001\n"
                     "initial_states:\n";
  for (int i = 0; i < 400; ++i) text += "  - [" + std::to_string(0.1 + 0.01 * i) + ", 0]\n";
  const std::string scenario = write("long.yaml", text);
  const std::string out = path("out.h5");
  const pid_t pid = fork();
  if (pid == 0) {
    const int devnull = open("/dev/null", O_WRONLY);
    dup2(devnull, 1);
    dup2(devnull, 2);
    execl(kExe.c_str(), kExe.c_str(), "run", scenario.c_str(), "-o", out.c_str(), "-q",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  ASSERT_GT(pid, 0);
  // The file appears at `out` once its header is complete (published by a rename).
  struct stat st {};
  for (int i = 0; i < 6000 && ::stat(out.c_str(), &st) != 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_EQ(::stat(out.c_str(), &st), 0) << "the first writer did not create its file in 60 s";
  ASSERT_EQ(::kill(pid, SIGSTOP), 0);
  const std::string second = write("short.yaml", kRunScenario);
  auto r = run_process(kExe + " run " + second + " -o " + out + " -q");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("exists"));
  r = run_process(kExe + " run " + second + " -o " + out + " -q --force");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("is open for writing by another process"));
  r = run_process(kExe + " sweep " + write("sw.yaml", sweep_scenario(2)) + " -o " + out + " -q --force");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("is open for writing by another process"));
  ASSERT_EQ(::kill(pid, SIGCONT), 0);
  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);  // interrupted: every completed run kept
  const auto dump = run_process("h5dump -a /format " + out);
  EXPECT_EQ(dump.exit_code, 0) << dump.err;
  EXPECT_THAT(dump.out, HasSubstr("ptsim run file"));
  EXPECT_EQ(temporary_files(), 0u);
}

// The file-size limit (ulimit -f; SIGXFSZ ignored, so write() fails with EFBIG as it fails with
// ENOSPC on a full disk) stops a sweep part-way: exit 1 naming the errno, rows_written counts
// only real rows (every index once, none of them a zero row), replay refuses a run that is not
// there, and --resume without the limit completes a table equal, bitwise, to a clean sweep.
TEST_F(OutputSafety, FailedWriteKeepsTheFinishedRowsAndResumes) {
  const std::string scenario = write("s.yaml", sweep_scenario(600));
  const std::string clean = path("clean.h5"), out = path("out.h5");
  ASSERT_EQ(run_process(kExe + " sweep " + scenario + " -o " + clean + " -q --chunk-size 16").exit_code, 0);
  // The size of the clean file (in 1 KiB blocks of bash's ulimit -f): each chunk reserves disk
  // space for itself and 64 KiB of metadata before it is written, so the sweep fails some chunks
  // before its end, after most of its rows.
  const auto limit_kib = std::filesystem::file_size(clean) / 1024;
  const auto r = run_process("bash -c \"trap '' XFSZ; ulimit -f " + std::to_string(limit_kib) +
                             "; exec " + kExe + " sweep " + scenario + " -o " + out +
                             " -q -j 1 --chunk-size 16\"");
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("File too large"));
  const auto partial = sorted_rows(out);
  EXPECT_GT(partial.size(), 0u);
  EXPECT_LT(partial.size(), 1200u);
  const auto truth = sorted_rows(clean);
  ASSERT_EQ(truth.size(), 1200u);
  std::set<std::uint64_t> seen;
  for (const auto& row : partial) {
    EXPECT_TRUE(seen.insert(row.index).second) << "duplicate index " << row.index;
    ASSERT_LT(row.index, truth.size());
    EXPECT_EQ(row.seed, truth[row.index].seed) << row.index;  // not a zero row
    EXPECT_TRUE(same_bits(row.settling_time, truth[row.index].settling_time)) << row.index;
  }
  // A run that is not in the file is not read past rows_written.
  const auto missing = run_process(kExe + " replay " + out + " --run 1199 -o " + path("r.h5"));
  EXPECT_EQ(missing.exit_code, 2) << missing.err;
  EXPECT_THAT(missing.err, HasSubstr("not computed yet"));
  const auto resumed = run_process(kExe + " sweep " + scenario + " -o " + out + " -q --resume");
  EXPECT_EQ(resumed.exit_code, 0) << resumed.err;
  const auto all = sorted_rows(out);
  ASSERT_EQ(all.size(), truth.size());
  for (std::size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(all[i].index, i);
    EXPECT_TRUE(same_bits(all[i].settling_time, truth[i].settling_time)) << i;
    EXPECT_TRUE(same_bits(all[i].final_residual, truth[i].final_residual)) << i;
    EXPECT_EQ(all[i].steps, truth[i].steps) << i;
  }
}

// A run that fails (max_steps 2) has NaN, not 0, as final residual and epsilon-settling times,
// in the run file and in the sweep rows.
TEST_F(OutputSafety, FailedRunsReportNaNForWhatTheyDidNotReach) {
  const std::string scenario =
      write("s.yaml", std::string(kRunScenario) + "integrator:\n  max_steps: 2\n");
  const std::string out = path("run.h5");
  const auto r = run_process(kExe + " run " + scenario + " -o " + out);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_THAT(r.out, HasSubstr("final_residual = nan"));
  const auto dump = run_process("h5dump -a /runs/0/final_residual " + out);
  EXPECT_THAT(dump.out, HasSubstr("nan")) << dump.out;
  const std::string sweep_in = write("sw.yaml", sweep_scenario(2, "output:\n  epsilons: [0.1]\n"));
  std::string text = slurp(sweep_in);
  text.replace(text.find("  rtol: 1.0e-8\n"), 15, "  rtol: 1.0e-8\n  max_steps: 2\n");
  write("sw.yaml", text);
  const std::string sweep = path("sweep.h5");
  const auto s = run_process(kExe + " sweep " + sweep_in + " -o " + sweep + " -q");
  EXPECT_EQ(s.exit_code, 1) << s.err;
  const auto rows = sorted_rows(sweep);
  ASSERT_EQ(rows.size(), 4u);
  for (const auto& row : rows) {
    EXPECT_EQ(row.status, ptsim::simulation::RunStatus::solver_failure);
    EXPECT_TRUE(std::isnan(row.final_residual)) << row.final_residual;
    ASSERT_EQ(row.epsilon_settling_times.size(), 1u);
    EXPECT_TRUE(std::isnan(row.epsilon_settling_times[0])) << row.epsilon_settling_times[0];
    EXPECT_TRUE(std::isnan(row.settling_time));
  }
}

// Scenario input is bounded: a device never ends (refused before reading), a pipe that never
// ends and a file above 16 MiB are refused after reading 16 MiB + 1 byte.
TEST_F(OutputSafety, InputSizeIsBounded) {
  auto r = run_process(kExe + " run /dev/zero -o " + path("o.h5"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("/dev/zero: cannot open (a device"));
  r = run_process("yes '# comment' | " + kExe + " run /dev/stdin -o " + path("o.h5"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("at most 16 MiB"));
  {
    std::ofstream big(path("big.yaml"));
    big << kRunScenario;
    const std::string comment(1023, '#');
    for (int i = 0; i < 16 * 1024 + 1; ++i) big << comment << "\n";
  }
  r = run_process(kExe + " run " + path("big.yaml") + " -o " + path("o.h5"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr(path("big.yaml") + ": expected a scenario file of at most 16 MiB"));
  EXPECT_FALSE(std::filesystem::exists(path("o.h5")));
}

// --chunk-size far beyond memory is refused before any work, naming the option and the bound.
TEST_F(OutputSafety, ChunkSizeIsBoundedBeforeAnyWork) {
  const std::string scenario = write("s.yaml", sweep_scenario(80));
  const auto r = run_process(kExe + " sweep " + scenario + " -o " + path("o.h5") +
                             " --chunk-size 30000000");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("--chunk-size 30000000: expected at most "));
  EXPECT_FALSE(std::filesystem::exists(path("o.h5")));
}

// SIGTERM during the set-up: the child blocks opening its scenario, a FIFO, with its signal
// handlers already installed; the signal arrives there; the set-up completes; exit 1 with a
// message, nothing written.
TEST_F(OutputSafety, SigtermDuringSetUpExitsOneWithAMessage) {
  for (const char* name : {"run", "sweep"}) {
    const std::string command = name;
    const std::string fifo = path(command + ".fifo"), out = path(command + ".h5");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    const std::string err = path(command + ".err");
    const pid_t pid = fork();
    if (pid == 0) {
      const int e = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
      dup2(e, 2);
      execl(kExe.c_str(), kExe.c_str(), command.c_str(), fifo.c_str(), "-o", out.c_str(), "-q",
            static_cast<char*>(nullptr));
      _exit(127);
    }
    ASSERT_GT(pid, 0);
    // Opening for writing returns once the child has opened the FIFO for reading.
    std::ofstream writer(fifo);
    ASSERT_EQ(::kill(pid, SIGTERM), 0);
    writer << sweep_scenario(2);
    writer.close();
    int status = 0;
    waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFEXITED(status)) << command << ": killed by signal " << WTERMSIG(status);
    EXPECT_EQ(WEXITSTATUS(status), 1) << command;
    EXPECT_THAT(slurp(err), HasSubstr("interrupted by signal 15 during the set-up")) << command;
    EXPECT_FALSE(std::filesystem::exists(out)) << command;
  }
}

// Design failures: a computed design that fails its own certificate (a chain of 21 integrators:
// rate error 1.5e-8 > 1e-9) is a failure of the computation, exit 1 as `ptsim design`; the
// fast-mode plant, whose run used to stop at the step cap, settles (exit 0); a plant
// whose A acts far faster than T gets a message naming that cause, whether the design's symptom
// is an SDP without solution (exit 1) or a rank test lost to the magnitude of A (exit 2).
TEST_F(OutputSafety, DesignFailuresHaveTheDocumentedExitCodeAndNameTheCause) {
  std::string chain = "plant:\n  A: [";
  std::string b = "  B: [", x0 = "  - [";
  const int n = 21;
  for (int i = 0; i < n; ++i) {
    chain += std::string(i ? ", " : "") + "[";
    for (int j = 0; j < n; ++j) chain += std::string(j ? ", " : "") + (j == i + 1 ? "1" : "0");
    chain += "]";
    b += std::string(i ? ", " : "") + (i == n - 1 ? "[1]" : "[0]");
    x0 += std::string(i ? ", " : "") + "0.1";
  }
  chain += "]\n" + b + "]\ninitial_states:\n" + x0 + "]\n";
  auto r = run_process(kExe + " run " + write("chain.yaml", chain) + " -o " + path("c.h5"));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("chain.yaml: design: the computed design fails the certificate"));
  r = run_process(kExe + " run " +
                  write("fast.yaml", "plant:\n  A: [[7000, 1], [-1, 6]]\n  B: [[0], [1]]\n"
                                     "initial_states:\n  - [1, 0]\n") +
                  " -o " + path("f.h5"));
  // The fast-mode plant is designed (at a time scale where its loop turns slowly enough to be
  // integrated: PrescribedTimeDesign::rotation_rate, sdp_time_scale), certified, and its run
  // settles (scenario_plant_fast_mode checks the settling time): exit 0.
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = run_process(kExe + " run " +
                  write("huge.yaml", "plant:\n  A: [[1.0e150, 1], [-1, -1.0e150]]\n  B: [[0], [1]]\n"
                                     "initial_states:\n  - [1, 0]\n") +
                  " -o " + path("h.h5"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("max |A_ij| * T = 1e+150, A acts on time scales far shorter than T"));
}

// Parse errors name the problem.
TEST_F(OutputSafety, CommandLineErrorsNameTheProblem) {
  auto r = run_process(kExe + " frobnicate x.yaml");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("unknown subcommand 'frobnicate'"));
  r = run_process(kExe + " replay s.h5 --run -1 -o " + path("r.h5"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--run"));
  EXPECT_THAT(r.err, Not(HasSubstr("18446744073709551615")));
  r = run_process(kExe);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("subcommand"));
}

}  // namespace
