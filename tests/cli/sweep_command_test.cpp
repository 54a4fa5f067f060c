// `ptsim sweep` and `ptsim replay` as processes: the table and statistics, 1 thread == 2 == 3
// threads bitwise, replay == row, SIGKILL then --resume with uneven run costs loses and duplicates
// nothing (== an uninterrupted sweep, bitwise), SIGTERM exits 1 with every completed chunk (the
// children are frozen whenever the test signals them: no race), solver failures are counted in
// the exit code, --resume refuses another scenario text, progress lines when not a terminal.
#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <thread>

#include "io/sweep_file.hpp"
#include "frozen_child.hpp"
#include "run_process.hpp"
#include "sweep/runner.hpp"

using ptsim::testing::kExe;
using ptsim::testing::run_process;
using ::testing::HasSubstr;

namespace {

const std::string kSource = PTSIM_SOURCE_DIR;

std::string temp_path(const std::string& name) {
  return "/tmp/ptsim_sweep_cli_" + std::to_string(::getpid()) + "_" + name;
}

// The paper's oscillator and gains; rtol 1e-8 for speed. grid: 2 controllers x 2 noise levels.
std::string scenario_text(int runs_per_cell, const std::string& extra_top = "",
                          const std::string& noise_period = "0.01") {
  return "plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\nT: 1.0\n"
         "design:\n  K0: [[1, 0]]\n  Gd: [[2, 0], [0, 1]]\n  X: [[1, -2], [-2, 5.5]]\n  K: [[-5.5, -3]]\n"
         "initial_states:\n  - [0.2, 0]\nhorizon: 1.5\nintegrator:\n  rtol: 1.0e-8\n" + extra_top +
         "noise:\n  kind: random\n  amplitude: 0.001\n  period: " + noise_period + "\n"
         "sweep:\n  runs_per_cell: " + std::to_string(runs_per_cell) +
         "\n  seed: 3\n  histogram_bins: 15\n"
         "  initial_state:\n    magnitude: {kind: log_uniform, min: 1.0e-2, max: 1.0}\n  grid:\n    controller: [ct, fxt]\n    noise_amplitude: [0, 1.0e-3]\n";
}

std::string write_scenario(const std::string& name, const std::string& text) {
  const std::string path = temp_path(name);
  std::ofstream(path) << text;
  return path;
}

std::vector<ptsim::io::SweepRow> sorted_rows(const std::string& path) {
  const auto f = ptsim::io::SweepFile::open(path, false);
  auto rows = f.read_rows(0, f.rows());
  std::sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.index < b.index; });
  return rows;
}

void expect_identical_tables(const std::string& a, const std::string& b) {
  const auto ra = sorted_rows(a), rb = sorted_rows(b);
  ASSERT_EQ(ra.size(), rb.size());
  for (std::size_t k = 0; k < ra.size(); ++k)
    ASSERT_EQ(ptsim::sweep::row_difference(ra[k], rb[k]), "") << "row " << k;
}

TEST(SweepCommand, WritesOneRowPerRunAndPerCellStatistics) {
  const std::string yaml = write_scenario("basic.yaml", scenario_text(10));
  const std::string out = temp_path("basic.h5");
  const auto r = run_process(kExe + " sweep " + yaml + " -o " + out + " --threads 2 --chunk-size 7");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("cell 0 (controller ct, noise_amplitude 0): 10 runs, 10 settled"));
  EXPECT_THAT(r.out, HasSubstr("wrote " + out + " (40 runs in 4 cells)"));
  const auto rows = sorted_rows(out);
  ASSERT_EQ(rows.size(), 40u);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    EXPECT_EQ(rows[k].index, k);
    EXPECT_EQ(rows[k].cell, k / 10);
  }
  // Exact measurement: u_ct settles at T = 1 from every x0 (error ~ rtol).
  for (std::size_t k = 0; k < 10; ++k) EXPECT_NEAR(rows[k].settling_time, 1.0, 1e-6);
  const auto dump = run_process("h5dump -d /cells/statistics/count -d /cells/controller " + out);
  EXPECT_EQ(dump.exit_code, 0) << dump.err;
  EXPECT_THAT(dump.out, HasSubstr("(0): 10,"));
  EXPECT_THAT(dump.out, HasSubstr("\"fxt\""));
  std::remove(out.c_str());
  std::remove(yaml.c_str());
}

// Rows bitwise (expect_identical_tables), and every object of the file but the run metadata
// (/scenario: created_utc, command_line) equal as h5diff compares them.
TEST(SweepCommand, OneTwoAndThreeThreadsGiveBitwiseIdenticalTables) {
  const std::string yaml = write_scenario("threads.yaml", scenario_text(6));
  const std::string a = temp_path("t1.h5"), b = temp_path("t2.h5"), c = temp_path("t3.h5");
  ASSERT_EQ(run_process(kExe + " sweep " + yaml + " -o " + a + " -q --threads 1").exit_code, 0);
  ASSERT_EQ(run_process(kExe + " sweep " + yaml + " -o " + b + " -q --threads 2").exit_code, 0);
  ASSERT_EQ(run_process(kExe + " sweep " + yaml + " -o " + c + " -q --threads 3").exit_code, 0);
  expect_identical_tables(a, b);
  expect_identical_tables(a, c);
  for (const auto& other : {b, c})
    for (const char* object : {"/runs", "/messages", "/cells", "/designs"}) {
      const auto d = run_process("h5diff -r " + a + " " + other + " " + object);
      EXPECT_EQ(d.exit_code, 0) << object << ": " << d.out << d.err;
    }
  std::remove(a.c_str());
  std::remove(b.c_str());
  std::remove(c.c_str());
  std::remove(yaml.c_str());
}

TEST(ReplayCommand, ReplaysARunAloneIdenticalToItsRowWithItsTrajectory) {
  const std::string yaml = write_scenario("replay.yaml", scenario_text(4));
  const std::string out = temp_path("replay.h5"), run = temp_path("run13.h5");
  ASSERT_EQ(run_process(kExe + " sweep " + yaml + " -o " + out + " -q").exit_code, 0);
  for (int i : {2, 13}) {  // an exact cell and a noisy one
    const auto r = run_process(kExe + " replay " + out + " --run " + std::to_string(i) + " -o " + run + " --force");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("statistics-only rerun identical to the sweep row (bitwise)"));
    // The trajectory rerun: the same run with dense samples, bitwise the row (the samples leave
    // the integration untouched: the controller's warm start is restored around them).
    const auto row = sorted_rows(out)[static_cast<std::size_t>(i)];
    const auto dump = run_process("h5dump -A -g /runs/" + std::to_string(i) + " " + run);
    EXPECT_EQ(dump.exit_code, 0) << dump.err;
    EXPECT_THAT(dump.out, HasSubstr(ptsim::simulation::to_string(row.status)));
    if (row.status == ptsim::simulation::RunStatus::settled) {
      const auto pos = r.out.find("settling_time = ");
      ASSERT_NE(pos, std::string::npos) << r.out;
      EXPECT_THAT(r.out, HasSubstr("trajectory rerun identical to the row (bitwise)"));
    }
    EXPECT_EQ(run_process("h5dump -H -d /runs/" + std::to_string(i) + "/x " + run).exit_code, 0);
  }
  const auto missing = run_process(kExe + " replay " + out + " --run 16 -o " + run + " --force");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.err, HasSubstr("the sweep has runs 0..15"));
  std::remove(out.c_str());
  std::remove(run.c_str());
  std::remove(yaml.c_str());
}

// --output-sampling log_to_T: the trajectory of a uniform sweep on the grid dense near T, with
// the arrival instant as a sample. Ground truth: the settling time printed is the stored row's
// (bitwise, the samples do not change the run), and the file's sample count is the log_to_T grid
// of the scenario (T = 1, horizon 1.5, h = 0.001: 900 + 221 + 1 + 500 = 1622, output_grid.hpp)
// plus the arrival instant, against 1501 on the uniform grid; an unknown grid name is bad usage.
TEST(ReplayCommand, OutputSamplingLogToTAddsTheSamplesNearTAndTheArrival) {
  const std::string yaml = write_scenario("replay_log.yaml", scenario_text(4));
  const std::string out = temp_path("replay_log.h5"), run = temp_path("run_log.h5");
  ASSERT_EQ(run_process(kExe + " sweep " + yaml + " -o " + out + " -q").exit_code, 0);
  const auto count = [&](const std::string& flags) {
    const auto r = run_process(kExe + " replay " + out + " --run 2 -o " + run + " --force " + flags);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("trajectory rerun identical to the row (bitwise)"));
    const auto dump = run_process("h5dump -H -d /runs/2/t " + run);
    const auto pos = dump.out.find("DATASPACE  SIMPLE { ( ");
    return pos == std::string::npos ? -1L : std::stol(dump.out.substr(pos + 22));
  };
  EXPECT_EQ(count(""), 1501);
  EXPECT_EQ(count("--output-sampling uniform"), 1501);
  EXPECT_EQ(count("--output-sampling log_to_T"), 1623);
  const auto bad = run_process(kExe + " replay " + out + " --run 2 -o " + run +
                               " --force --output-sampling dense");
  EXPECT_EQ(bad.exit_code, 2);
  std::remove(out.c_str());
  std::remove(run.c_str());
  std::remove(yaml.c_str());
}

long rows_written(const std::string& out) {
  const auto r = run_process("HDF5_USE_FILE_LOCKING=FALSE h5dump -a /runs/rows_written " + out);
  const auto pos = r.out.find("(0): ");
  if (r.exit_code != 0 || pos == std::string::npos) return -1;
  return std::stol(r.out.substr(pos + 5));
}

// A child `ptsim sweep` with 2 threads and the given chunk size, frozen until the test lets it
// run (frozen_child.hpp); its progress is the rows in its file.
ptsim::testing::FrozenChild frozen_sweep(const std::string& yaml, const std::string& out,
                                         const std::string& chunk) {
  return ptsim::testing::FrozenChild(
      {kExe, "sweep", yaml, "-o", out, "--quiet", "--threads", "2", "--chunk-size", chunk},
      [out] { return rows_written(out); });
}

// 160 runs of uneven cost: initial states up to ||x0|| = 1.5 under noise 1e-3, whose runs
// follow the noise near the origin for many steps (measured 2026-12-18: 291 to 9,029 steps per
// run, 31x; the noise-free cells 291 to 393, the noisy ones 1,723 to 9,029; none failed).
const std::string kUnevenScenario = [] {
  std::string s = scenario_text(40);
  const std::string from = "max: 1.0}", to = "max: 1.5}";
  s.replace(s.find(from), from.size(), to);
  return s;
}();

// Killed mid-way (at least half of the 160 rows on disk, runs taken one by one by 2 threads, so
// rows complete out of index order around the kill), resumed with another chunk size: the table
// equals the uninterrupted sweep's, and so does every object of the file but the run metadata
// (/scenario: created_utc, command_line, resume_count), as h5diff compares them -- the written
// units are always a prefix in index order, so even the row order is the same.
TEST(SweepCommand, SigkillThenResumeLosesNothingAndDuplicatesNothingWithUnevenRunCosts) {
  const std::string yaml = write_scenario("kill.yaml", kUnevenScenario);
  const std::string out = temp_path("kill.h5"), ref = temp_path("kill_ref.h5");
  {
    auto child = frozen_sweep(yaml, out, "4");
    ASSERT_TRUE(child.frozen());
    const long before = child.run_until(80);
    ASSERT_GE(before, 80) << "the child exited (" << child.how_it_ended()
                          << "), or wrote too few chunks in 60 s, before it was signalled";
    const int status = child.signal_and_wait(SIGKILL);
    ASSERT_TRUE(WIFSIGNALED(status));
    const long after = rows_written(out);
    ASSERT_EQ(after, before);  // frozen from the count to the kill
    ASSERT_LT(after, 160);
    EXPECT_EQ(after % 4, 0);  // whole chunks
  }
  const auto r = run_process("HDF5_USE_FILE_LOCKING=FALSE " + kExe + " sweep " + yaml + " -o " + out +
                             " --resume -q --chunk-size 5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = sorted_rows(out);
  ASSERT_EQ(rows.size(), 160u);
  for (std::size_t k = 0; k < rows.size(); ++k) ASSERT_EQ(rows[k].index, k);  // none lost, none twice
  // The reference's chunk size is the killed sweep's: the file records it (/runs chunk_rows).
  ASSERT_EQ(run_process(kExe + " sweep " + yaml + " -o " + ref + " -q --threads 2 --chunk-size 4").exit_code, 0);
  expect_identical_tables(out, ref);
  for (const char* object : {"/runs", "/messages", "/cells", "/designs"}) {
    const auto d = run_process("h5diff -r " + out + " " + ref + " " + object);
    EXPECT_EQ(d.exit_code, 0) << object << ": " << d.out << d.err;
  }
  const auto dump = run_process("h5dump -a /cells/statistics/complete -a /scenario/resume_count " + out);
  EXPECT_THAT(dump.out, HasSubstr("(0): 1"));
  // The costs are uneven indeed (what the test is about): the most expensive run at least 10x
  // the steps of the cheapest (measured 31x, comment above; 10x leaves room for cheaper noisy
  // runs from a better integration of the noise that keep the costs uneven).
  std::int64_t lo = INT64_MAX, hi = 0;
  for (const auto& row : rows) lo = std::min(lo, row.steps), hi = std::max(hi, row.steps);
  EXPECT_GE(hi, 10 * lo) << "cheapest " << lo << " steps, most expensive " << hi;
  std::remove(out.c_str());
  std::remove(ref.c_str());
  std::remove(yaml.c_str());
}

TEST(SweepCommand, SigtermExitsOneWithEveryCompletedChunkAndTheFileClosed) {
  const std::string yaml = write_scenario("term.yaml", kUnevenScenario);
  const std::string out = temp_path("term.h5");
  {
    auto child = frozen_sweep(yaml, out, "4");
    ASSERT_TRUE(child.frozen());
    ASSERT_GE(child.run_until(4), 4) << "the child exited, or wrote no chunks in 60 s, before it was signalled";
    const int status = child.signal_and_wait(SIGTERM);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 1);
  }
  // Opens without disabling file locking: the writer closed it.
  const auto f = ptsim::io::SweepFile::open(out, false);
  EXPECT_GE(f.rows(), 4u);
  EXPECT_LT(f.rows(), 160u);
  EXPECT_EQ(f.rows() % 4, 0u);
  const auto dump = run_process("h5dump -a /cells/statistics/complete " + out);
  EXPECT_EQ(dump.exit_code, 0) << dump.err;
  EXPECT_THAT(dump.out, HasSubstr("(0): 0"));
  std::remove(out.c_str());
  std::remove(yaml.c_str());
}

// A run in progress when the signal comes: the frozen tv loop of rand04_stiff under held noise
// (cell 1; simulator.cpp, kLinearSubstepsPerStep) sub-steps until max_steps 5000 x 1000, short
// of the 6.2e6 its horizon needs since the at-rest floor (LinearSegmentPropagator::rest_floor):
// 1.32 s of CPU on an idle machine before its solver_failure (2026-12-25; cell 0 without noise
// is cheap). At max_steps 2000 it took 0.56 s and once ended before the signal in CI: 1.32 s
// leaves it ~1 s after the signal. Signalled 0.2 s after the cheap row is written, the long run ends within a poll (~1 ms) and is not a row:
// its unit (chunk size 1) stays to --resume, which recomputes it, and the file then equals an
// uninterrupted sweep's bitwise. Before the stop request the sweep waited for the whole run.
TEST(SweepCommand, SignalEndsARunInProgressAndResumeRecomputesIt) {
  std::string text;
  {
    std::ifstream in(kSource + "/tests/data/random_plant_rand04_stiff.yaml");
    for (std::string line; std::getline(in, line);)
      if (line.rfind("integrator:", 0) != 0 && line.rfind("output:", 0) != 0) text += line + "\n";
  }
  text += "integrator: {max_steps: 5000}\nnoise: {kind: random, amplitude: 0.001, period: 0.01}\n"
          "sweep:\n  runs_per_cell: 1\n  seed: 5\n  initial_state:\n"
          "    magnitude: {kind: fixed, value: 1.0}\n  grid:\n    noise_amplitude: [0, 1.0e-3]\n";
  const std::string yaml = write_scenario("long_run.yaml", text);
  const std::string out = temp_path("long_run.h5"), ref = temp_path("long_run_ref.h5");
  {
    long slices = 0;
    ptsim::testing::FrozenChild child(
        {kExe, "sweep", yaml, "-o", out, "--quiet", "--threads", "2", "--chunk-size", "1"},
        [&] { return rows_written(out) >= 1 ? ++slices : 0; });
    ASSERT_TRUE(child.frozen());
    ASSERT_GE(child.run_until(2, std::chrono::milliseconds(100)), 2)
        << "the child exited (" << child.how_it_ended() << ") before it was signalled";
    ASSERT_EQ(rows_written(out), 1);
    const double cpu_at_signal = child.cpu_seconds();
    ASSERT_GT(cpu_at_signal, 0.0);
    const auto signalled = std::chrono::steady_clock::now();
    double cpu_at_exit = 0;
    const int status = child.signal_and_wait(SIGTERM, &cpu_at_exit);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - signalled).count();
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 1);
    // The long run had ~1 s of CPU left; the stop, the statistics and the exit take
    // milliseconds (CPU time: independent of the machine's load; the wall clock a loose bound).
    EXPECT_LT(cpu_at_exit - cpu_at_signal, 0.1);
    EXPECT_LT(wall, 1.5);
  }
  EXPECT_EQ(ptsim::io::SweepFile::open(out, false).rows(), 1u);  // the interrupted run is no row
  const auto resumed = run_process(kExe + " sweep " + yaml + " -o " + out + " --resume -q");
  EXPECT_EQ(resumed.exit_code, 1) << resumed.err;  // the long run's solver_failure
  EXPECT_THAT(resumed.err, HasSubstr("1 of 2 runs failed"));
  ASSERT_EQ(run_process(kExe + " sweep " + yaml + " -o " + ref + " -q --threads 1 --chunk-size 1").exit_code, 1);
  expect_identical_tables(out, ref);
  for (const char* object : {"/runs", "/messages", "/cells"}) {
    const auto d = run_process("h5diff -r " + out + " " + ref + " " + object);
    EXPECT_EQ(d.exit_code, 0) << object << ": " << d.out << d.err;
  }
  std::remove(out.c_str());
  std::remove(ref.c_str());
  std::remove(yaml.c_str());
}

TEST(SweepCommand, SolverFailuresAreRecordedAndCountedInTheExitCode) {
  const std::string yaml = write_scenario(
      "fail.yaml", scenario_text(3, "").replace(scenario_text(3, "").find("  rtol: 1.0e-8\n"), 15,
                                                "  rtol: 1.0e-8\n  max_steps: 2\n"));
  const std::string out = temp_path("fail.h5");
  const auto r = run_process(kExe + " sweep " + yaml + " -o " + out + " -q");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("12 of 12 runs failed"));
  const auto rows = sorted_rows(out);
  ASSERT_EQ(rows.size(), 12u);
  for (const auto& row : rows) {
    EXPECT_EQ(row.status, ptsim::simulation::RunStatus::solver_failure);
    EXPECT_THAT(row.message, HasSubstr("max_steps (2) reached"));
  }
  std::remove(out.c_str());
  std::remove(yaml.c_str());
}

TEST(SweepCommand, ResumeRefusesAFileOfAnotherScenarioText) {
  const std::string yaml = write_scenario("a.yaml", scenario_text(2));
  const std::string other = write_scenario("b.yaml", scenario_text(3));
  const std::string out = temp_path("mismatch.h5");
  ASSERT_EQ(run_process(kExe + " sweep " + yaml + " -o " + out + " -q").exit_code, 0);
  const auto r = run_process(kExe + " sweep " + other + " -o " + out + " --resume");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("different scenario text"));
  // Resuming a complete sweep runs nothing and succeeds.
  const auto again = run_process(kExe + " sweep " + yaml + " -o " + out + " --resume");
  EXPECT_EQ(again.exit_code, 0) << again.err;
  EXPECT_THAT(again.out, HasSubstr("0 resumed"));
  std::remove(out.c_str());
  std::remove(yaml.c_str());
  std::remove(other.c_str());
}

TEST(SweepCommand, BadInputExitsTwo) {
  const auto none = run_process(kExe + " sweep " + kSource + "/scenarios/oscillator_nominal.yaml -o " +
                                temp_path("none.h5"));
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_THAT(none.err, HasSubstr("no sweep block"));
  const auto bad = run_process(kExe + " sweep " + kSource + "/tests/data/bad/sweep_runs_negative.yaml -o " +
                               temp_path("bad.h5"));
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.err, HasSubstr("sweep_runs_negative.yaml:8:18: sweep.runs_per_cell:"));
}

// The file is created on a thread while the first runs are computed (execute.hpp); a creation
// that fails (here: the output's directory does not exist, which the set-up's checks allow)
// stops the sweep at the writer's next poll, not after the runs: of 4,000 runs in one chunk, the
// progress lines (every 10 ms) never reach the end, and the error names the file (exit 1).
TEST(SweepCommand, AFileThatCannotBeCreatedStopsTheSweepAtOnce) {
  const std::string yaml = write_scenario("uncreatable.yaml", scenario_text(1000));
  const std::string out = temp_path("no_such_directory") + "/out.h5";
  const auto r = run_process(kExe + " sweep " + yaml + " -o " + out +
                             " --progress-interval 0.01 --chunk-size 100000 --threads 1");
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("ptsim sweep: " + out + ": "));
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("4000/4000 runs")));
  std::remove(yaml.c_str());
}

TEST(SweepCommand, PrintsPlainProgressLinesWhenNotATerminal) {
  const std::string yaml = write_scenario("progress.yaml", scenario_text(10));
  const std::string out = temp_path("progress.h5");
  const auto r = run_process(kExe + " sweep " + yaml + " -o " + out + " --progress-interval 0.01 --chunk-size 2");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("ptsim sweep: 40/40 runs (100.0%)"));
  EXPECT_THAT(r.err, HasSubstr("runs/s, ETA"));
  EXPECT_EQ(r.err.find('\r'), std::string::npos);
  std::remove(out.c_str());
  std::remove(yaml.c_str());
}

TEST(SweepCommand, RunOnASweepFileIgnoresTheSweepBlock) {
  const std::string yaml = write_scenario("run.yaml", scenario_text(5));
  const auto r = run_process(kExe + " run " + yaml + " -o " + temp_path("run.h5") + " -q");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::remove(temp_path("run.h5").c_str());
  std::remove(yaml.c_str());
}

}  // namespace
