// End-to-end tests of `ptsim run`: the shipped default scenario settles at T = 1 and the HDF5
// file has the documented layout (read back with h5py, an independent reader); bad input exits
// with 2 and one message; --quiet silences the per-run lines.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>

#include "run_process.hpp"

using ptsim::testing::kExe;
using ptsim::testing::run_process;
using ::testing::HasSubstr;

namespace {

const std::string kScenarios = std::string(PTSIM_SOURCE_DIR) + "/scenarios/";
const std::string kPython = "/usr/bin/python3";

std::string temp_path(const std::string& name) {
  return "/tmp/ptsim_run_test_" + std::to_string(::getpid()) + "_" + name;
}

TEST(RunCommand, DefaultScenarioSettlesAtTAndWritesTheDocumentedLayout) {
  const std::string out = temp_path("nominal.h5");
  const auto r = run_process(kExe + " run " + kScenarios + "oscillator_nominal.yaml -o " + out);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("run 0: x0 = [0.2, 0]  settled  settling_time = 1.0000000000"));
  // h5py reads the layout of the README; the settling time is T = 1 to 1e-10 (the simulator's
  // required accuracy), x is K x n with K = horizon / sample_period + 1 = 2001 samples.
  const std::string script =
      "import h5py, math\n"
      "f = h5py.File('" + out + "', 'r')\n"
      "assert 'oscillator_nominal' in f['scenario'].attrs['yaml'] or 'name' in f['scenario'].attrs['yaml']\n"
      "assert f['design/K'].shape == (1, 2) and abs(f['design/K'][0, 0] + 5.5) < 1e-15\n"
      "run = f['runs/0']\n"
      "assert run['x'].shape == (2001, 2), run['x'].shape\n"
      "assert run['u'].shape == (2001, 1) and run['r'].shape == (2001,)\n"
      "assert abs(run.attrs['settling_time'] - 1.0) < 1e-10\n"
      "assert run.attrs['status'] == 'settled'\n"
      "s = f['summary'][:]\n"
      "assert len(s) == 1 and abs(s['settling_time'][0] - 1.0) < 1e-10 and s['status'][0] == 0\n"
      "assert abs(run['x'][0, 0] - 0.2) < 1e-15 and run['x'][-1, 0] == 0.0\n"
      "print('ok')\n";
  std::ofstream(temp_path("check.py")) << script;
  const auto py = run_process(kPython + " " + temp_path("check.py"));
  if (py.err.find("No module named 'h5py'") != std::string::npos) GTEST_SKIP() << "no h5py";
  EXPECT_EQ(py.exit_code, 0) << py.err;
  EXPECT_THAT(py.out, HasSubstr("ok"));
  std::remove(out.c_str());
  std::remove(temp_path("check.py").c_str());
}

TEST(RunCommand, QuietPrintsNothingOnSuccess) {
  const std::string out = temp_path("quiet.h5");
  const auto r = run_process(kExe + " run " + kScenarios + "oscillator_nominal.yaml -o " + out + " --quiet");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "");
  std::remove(out.c_str());
}

TEST(RunCommand, BadScenarioExitsWithTwoAndOneMessage) {
  const std::string bad = std::string(PTSIM_SOURCE_DIR) + "/tests/data/bad/";
  const auto r = run_process(kExe + " run " + bad + "unknown_key.yaml -o " + temp_path("bad.h5"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("unknown_key.yaml:"));
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  const auto missing = run_process(kExe + " run /nonexistent.yaml -o " + temp_path("bad.h5"));
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.err, HasSubstr("/nonexistent.yaml: cannot open"));
}

}  // namespace
