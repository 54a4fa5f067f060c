// Reliability of `ptsim run` as a process: every malformed scenario of the
// corpus exits with 2 and one message naming the file; solver failures are statuses and the exit
// code says how many runs failed; an interrupted or killed run keeps every completed run.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "frozen_child.hpp"
#include "run_process.hpp"

using ptsim::testing::kExe;
using ptsim::testing::run_process;
using ::testing::AnyOf;
using ::testing::HasSubstr;

namespace {

const std::string kSource = PTSIM_SOURCE_DIR;

std::string reliability_temp_path(const std::string& name) {
  return "/tmp/ptsim_reliability_" + std::to_string(::getpid()) + "_" + name;
}

TEST(Reliability, EveryMalformedScenarioExitsWithTwoAndOneMessageNamingTheFile) {
  std::size_t count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(kSource + "/tests/data/bad")) {
    const std::string path = entry.path().string();
    const auto r = run_process(kExe + " run " + path + " -o " + reliability_temp_path("bad.h5"));
    EXPECT_EQ(r.exit_code, 2) << path << "\n" << r.err;
    EXPECT_THAT(r.err, HasSubstr(path + ":")) << path;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << path << "\n" << r.err;
    EXPECT_EQ(r.out, "") << path;
    ++count;
  }
  EXPECT_GE(count, 30u);
}

// A scenario that designs from an uncontrollable pair: exit 2, the file and the rank in the message.
TEST(Reliability, UncontrollablePlantInAScenarioIsBadInput) {
  const std::string path = reliability_temp_path("uncontrollable.yaml");
  std::ofstream(path) << "plant:\n  A: [[1, 0], [0, 2]]\n  B: [[1], [0]]\ninitial_states:\n  - [1, 1]\n";
  const auto r = run_process(kExe + " run " + path + " -o " + reliability_temp_path("u.h5"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr(path + ": design:"));
  EXPECT_THAT(r.err, HasSubstr("uncontrollable"));
  std::remove(path.c_str());
}

// Scenarios that load and design but that a simulator refuses (its own checks name the field,
// not the file): exit 2 and one line naming the file, the field and the cause. Before, the delay
// case printed "disturbance map: entry (1, 1) is -nan" without a disturbance, and neither named
// the file. The fast-mode plant (eigenvalue 7000) with tau = 0.25: e^{A tau} grows by e^{1750}
// (closed form in tests/simulation/predictor_test.cpp); four integrators at h = 1e-4:
// reachable for every h, conditioned ~2e-11 (tests/control/sampled_feedback_test.cpp).
TEST(Reliability, SimulatorRefusalsNameTheFileTheFieldAndTheCause) {
  struct Case {
    const char* name;
    const char* text;
    const char* field;
    const char* cause;
  };
  const Case cases[] = {
      {"delay_overflow.yaml",
       "plant:\n  A: [[7000, 1], [-1, 6]]\n  B: [[0], [1]]\ninitial_states:\n  - [1.0e-3, 1]\n"
       "delay:\n  tau: 0.25\nhorizon: 2.5\n",
       "delay.tau", "overflows double precision"},
      {"sampled_unreachable.yaml",
       "plant:\n  A: [[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [0, 0, 0, 0]]\n"
       "  B: [[0], [0], [0], [1]]\ninitial_states:\n  - [1, 0, 0, 0]\n"
       "sampling:\n  scheme: consistent\n  period: 1.0e-4\n",
       "sampling.period", "not numerically"},
  };
  for (const Case& c : cases) {
    const std::string path = reliability_temp_path(c.name);
    std::ofstream(path) << c.text;
    const auto r = run_process(kExe + " run " + path + " -o " + reliability_temp_path("refused.h5"));
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_THAT(r.err, HasSubstr(path + ": " + c.field + ":"));
    EXPECT_THAT(r.err, HasSubstr(c.cause));
    EXPECT_THAT(r.err, ::testing::Not(HasSubstr("nan")));
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    std::remove(path.c_str());
  }
}

// The time scale of A against T (closed_loop_spec.hpp): the paper's oscillator with its gains has
// T ||B K0|| ~ 0.43 T^2 in the simulator's coordinates; at T = 1e6 (4.3e11) and at T = 1,500
// (9.6e5, the first measured T whose settling time left its error estimate) it is refused with
// exit 2 naming plant.A and T and the supported bound; at T = 1,000 (4.3e5) it runs and settles.
TEST(Reliability, PlantTooFastForTheTimeScaleOfTIsBadInputNamingPlantAAndT) {
  const std::string path = reliability_temp_path("oscillator_long_T.yaml");
  for (const char* T : {"1.0e6", "1500", "1000"}) {
    std::ofstream(path) << "plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\nT: " << T
                        << "\ndesign:\n  K0: [[1, 0]]\n  Gd: [[2, 0], [0, 1]]\n"
                           "  X: [[1, -2], [-2, 5.5]]\n  K: [[-5.5, -3]]\n"
                           "initial_states:\n  - [0.2, 0]\nhorizon: 2.0e6\n"
                           "output:\n  sample_period: 1000\n";
    const auto r = run_process(kExe + " run " + path + " -o " + reliability_temp_path("t.h5") + " --force");
    SCOPED_TRACE(std::string("T = ") + T);
    if (std::string(T) == "1000") {
      EXPECT_EQ(r.exit_code, 0) << r.err;
      EXPECT_THAT(r.out, HasSubstr("settled"));
      continue;
    }
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_THAT(r.err, HasSubstr(path + ": plant.A, T: "));
    EXPECT_THAT(r.err, HasSubstr("expected at most 500000 (the supported range of A against T"));
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  std::remove(path.c_str());
  std::remove(reliability_temp_path("t.h5").c_str());
}

// max_steps too small: every run records solver_failure with the reason, all runs are still
// written, and the exit code is 1 with the count of failed runs.
TEST(Reliability, SolverFailuresAreStatusesAndTheExitCodeCountsThem) {
  const std::string path = reliability_temp_path("max_steps.yaml");
  std::ofstream(path) << "plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\n"
                         "initial_states:\n  - [0.2, 0]\n  - [0.7, 0]\n"
                         "integrator:\n  max_steps: 2\n";
  const std::string out = reliability_temp_path("max_steps.h5");
  const auto r = run_process(kExe + " run " + path + " -o " + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr("run 0: x0 = [0.2, 0]  solver_failure"));
  EXPECT_THAT(r.out, HasSubstr("max_steps (2) reached"));
  EXPECT_THAT(r.out, HasSubstr("run 1: x0 = [0.7, 0]  solver_failure"));
  EXPECT_THAT(r.err, HasSubstr("2 of 2 runs failed"));
  const auto dump = run_process("h5dump -A -g /runs/1 " + out);
  EXPECT_EQ(dump.exit_code, 0) << dump.err;
  EXPECT_THAT(dump.out, HasSubstr("solver_failure"));
  std::remove(path.c_str());
  std::remove(out.c_str());
}

// A long scenario (noisy runs: each ~200 re-initialisations, 400 of them).
void write_long_scenario(const std::string& scenario) {
  std::ofstream s(scenario);
  s << "plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\n"
       "noise:\n  kind: random\n  amplitude: 0.01\n  period: 0.001\n"
       "horizon: 2.0\ninitial_states:\n";
  for (int i = 0; i < 400; ++i) s << "  - [" << 0.1 + 0.01 * i << ", 0]\n";
}

// Runs completed so far, read with h5dump (an independent reader; HDF5 file locking is off so
// that a file a killed writer left open can be read).
long completed_runs(const std::string& out) {
  const auto r = run_process("HDF5_USE_FILE_LOCKING=FALSE h5dump -H -d /summary " + out);
  if (r.exit_code != 0) return -1;
  const auto pos = r.out.find("DATASPACE  SIMPLE { ( ");
  if (pos == std::string::npos) return -1;
  return std::stol(r.out.substr(pos + 22));
}

// `ptsim run` of the long scenario as a frozen child (frozen_child.hpp): it runs until at least 3
// runs are in its file, and is signalled while frozen, so it is still running then, whatever the
// machine's load.
void kill_after_some_runs(int signal_number, long* runs_at_kill, int* exit_status,
                          const std::string& out) {
  const std::string scenario = reliability_temp_path("long_" + std::to_string(signal_number) + ".yaml");
  write_long_scenario(scenario);
  ptsim::testing::FrozenChild child({kExe, "run", scenario, "-o", out, "--quiet"},
                                    [out] { return completed_runs(out); });
  ASSERT_TRUE(child.frozen());
  const long n = child.run_until(3, std::chrono::milliseconds(100));
  ASSERT_GE(n, 3) << "the child exited, or wrote fewer than 3 runs in 60 s, before it was signalled";
  ASSERT_LT(n, 400) << "the child finished every run before it was signalled";
  *exit_status = child.signal_and_wait(signal_number);
  *runs_at_kill = n;
  std::remove(scenario.c_str());
}

// SIGTERM: the current run ends (status interrupted, unless the signal came between two runs),
// the file is closed, exit code 1, fewer than all runs, and every run before it is complete (its
// group has the samples and a status).
TEST(Reliability, SigtermStopsTheCurrentRunWithEverythingWritten) {
  const std::string out = reliability_temp_path("term.h5");
  long before = 0;
  int status = 0;
  kill_after_some_runs(SIGTERM, &before, &status, out);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  const long after = completed_runs(out);
  EXPECT_GE(after, before);
  EXPECT_LT(after, 400);
  const auto last = run_process("h5dump -A -g /runs/" + std::to_string(after - 1) + " " + out);
  EXPECT_EQ(last.exit_code, 0) << last.err;
  EXPECT_THAT(last.out, AnyOf(HasSubstr("interrupted at t = "), HasSubstr("not_settled")));
  const auto before_last = run_process("h5dump -A -g /runs/" + std::to_string(after - 2) + " " + out);
  EXPECT_THAT(before_last.out, HasSubstr("not_settled"));
  std::remove(out.c_str());
}

// SIGINT in the middle of one long run: the frozen tv loop of rand04_stiff under held noise over
// a horizon of 50 T sub-steps each held value to its rest point's rounding floor (~6.6e4 sub-steps
// per held value, LinearSegmentPropagator::rest_floor): ~1.3 s of CPU per T after T (measured
// 2026-12-25: t = 5.97 after 8 s), over a minute in all (the horizon 2 T of the shipped file
// takes 1.7 s, too short to be sure of signalling it mid-run; before the stop request `ptsim run`
// waited for all of it). Now the run ends within a poll (~1 ms), is written
// with status interrupted and its samples up to the t of its message, and the command exits 1.
// The child runs 0.5 s after its file exists (set-up done: the run has begun), then is signalled.
TEST(Reliability, SigintEndsALongRunAtOnceWithItsSamplesWritten) {
  const std::string scenario = reliability_temp_path("long_run.yaml");
  {
    std::ifstream in(kSource + "/tests/data/random_plant_rand04_stiff.yaml");
    std::string text;
    for (std::string line; std::getline(in, line);)
      text += (line == "horizon: 2.0" ? std::string("horizon: 50.0") : line) + "\n";
    ASSERT_NE(text.find("horizon: 50.0"), std::string::npos);
    std::ofstream(scenario) << text << "noise: {kind: random, amplitude: 0.001, period: 0.01}\n";
  }
  const std::string out = reliability_temp_path("long_run.h5");
  long slices = 0;
  ptsim::testing::FrozenChild child({kExe, "run", scenario, "-o", out, "--quiet"}, [&] {
    return std::filesystem::exists(out) ? ++slices : 0;
  });
  ASSERT_TRUE(child.frozen());
  ASSERT_GE(child.run_until(5, std::chrono::milliseconds(100)), 5)
      << "the child exited (" << child.how_it_ended() << ") before it was signalled";
  const double cpu_at_signal = child.cpu_seconds();
  ASSERT_GT(cpu_at_signal, 0.0);
  const auto signalled = std::chrono::steady_clock::now();
  double cpu_at_exit = 0;
  const int status = child.signal_and_wait(SIGINT, &cpu_at_exit);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - signalled).count();
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  // The run had over a minute of CPU left; the stop, the last write and the exit take milliseconds. The
  // CPU time is the measure (independent of the machine's load), the wall clock a loose bound.
  EXPECT_LT(cpu_at_exit - cpu_at_signal, 0.2);
  EXPECT_LT(wall, 2.0);
  const auto attrs = run_process("h5dump -A -g /runs/0 " + out);
  ASSERT_EQ(attrs.exit_code, 0) << attrs.err;
  EXPECT_THAT(attrs.out, HasSubstr("\"interrupted\""));
  const auto pos = attrs.out.find("interrupted at t = ");
  ASSERT_NE(pos, std::string::npos) << attrs.out;
  const double t_stop = std::stod(attrs.out.substr(pos + 19));
  EXPECT_GT(t_stop, 0.0);
  EXPECT_LT(t_stop, 50.0);  // the horizon
  // The samples (output.sample_period 0.001 from t = 0) up to t_stop: floor(1000 t_stop) + 1 of
  // them (t_stop printed to 6 digits: +-1).
  const auto header = run_process("h5dump -H -d /runs/0/t " + out);
  const auto dims = header.out.find("DATASPACE  SIMPLE { ( ");
  ASSERT_NE(dims, std::string::npos) << header.out << header.err;
  const long samples = std::stol(header.out.substr(dims + 22));
  EXPECT_NEAR(static_cast<double>(samples), std::floor(1000 * t_stop) + 1, 1.0);
  const auto summary = run_process("h5dump -d /summary " + out);
  EXPECT_THAT(summary.out, HasSubstr("4 interrupted"));  // the status_codes attribute
  std::remove(scenario.c_str());
  std::remove(out.c_str());
}

// SIGKILL: no chance to clean up; the file still opens and holds every run completed before.
TEST(Reliability, SigkillLeavesAReadableFileWithEveryCompletedRun) {
  const std::string out = reliability_temp_path("kill.h5");
  long before = 0;
  int status = 0;
  kill_after_some_runs(SIGKILL, &before, &status, out);
  ASSERT_TRUE(WIFSIGNALED(status));
  const long after = completed_runs(out);
  EXPECT_GE(after, before);
  const auto dump = run_process("HDF5_USE_FILE_LOCKING=FALSE h5dump -A -g /runs/" +
                                std::to_string(before - 1) + " " + out);
  EXPECT_EQ(dump.exit_code, 0) << dump.err;
  EXPECT_THAT(dump.out, HasSubstr("final_residual"));
  std::remove(out.c_str());
}

}  // namespace
