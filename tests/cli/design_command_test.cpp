// End-to-end tests of `ptsim design`: exit codes, the JSON keys promised by the README, and the
// paper's oscillator (Numerical Example: K0 = (1 0), Gd = diag(2, 1)).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "run_process.hpp"

using ptsim::testing::run_process;
using ::testing::HasSubstr;

namespace {

const std::string kExe = PTSIM_EXE;

TEST(DesignCommand, OscillatorJsonHasEveryKeyAndThePapersGains) {
  const auto r = run_process(kExe + " design --A '0 1; -1 0' --B '0; 1' --T 1 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"G0", "Y0", "Gd", "K0", "A0", "X", "Y", "K", "KT", "PT", "certificate"})
    EXPECT_TRUE(j.contains(key)) << key;
  // K0 is a row vector: [[1, 0]]. Tolerance 1e-12: the staircase solve of eq. Y_0G_0 is a 6x6
  // least-squares problem with O(1) data, exact up to a few ulps.
  ASSERT_EQ(j["K0"].size(), 1u);
  EXPECT_NEAR(j["K0"][0][0].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(j["K0"][0][1].get<double>(), 0.0, 1e-12);
  EXPECT_NEAR(j["Gd"][0][0].get<double>(), 2.0, 1e-12);
  EXPECT_NEAR(j["Gd"][1][1].get<double>(), 1.0, 1e-12);
  EXPECT_TRUE(j["certificate"]["valid"].get<bool>());
}

TEST(DesignCommand, TextOutputShowsTheCertificate) {
  const auto r = run_process(kExe + " design --A '0 1; -1 0' --B '0; 1' --T 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("certificate (valid)"));
  EXPECT_THAT(r.out, HasSubstr("lambda_min(Gd X + X Gd^T)"));
}

TEST(DesignCommand, BadInputExitsWithTwoAndNamesTheField) {
  struct Case {
    std::string args, message;
  };
  const Case cases[] = {
      {"--A '1 0; 0 2' --B '1; 0'", "uncontrollable"},
      {"--A '0 1; -1 0' --B '0; 1; 2'", "expected 2x"},
      {"--A '0 nan; -1 0' --B '0; 1'", "--A"},
      {"--A '0 1; -1 0' --B '0; 1' --T 0", "T"},
      {"--A '0 1; -1 0' --B '0; 1' --T -1", "T"},
      {"--A '0 1; -1' --B '0; 1'", "row 2 has 1 entries"},
      {"--A '0 1; -1 0' --B '0; x'", "expected a number"},
      {"--B '0; 1'", "--A"},
  };
  for (const auto& c : cases) {
    const auto r = run_process(kExe + " design " + c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_THAT(r.err, HasSubstr(c.message)) << c.args;
  }
}

TEST(DesignCommand, HelpDescribesEveryOption) {
  const auto top = run_process(kExe + " --help");
  EXPECT_EQ(top.exit_code, 0);
  EXPECT_THAT(top.out, HasSubstr("design"));
  const auto r = run_process(kExe + " design --help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* opt : {"--A", "--B", "--T", "--json"}) EXPECT_THAT(r.out, HasSubstr(opt));
}

TEST(DesignCommand, UnknownSubcommandIsBadInput) {
  const auto r = run_process(kExe + " frobnicate");
  EXPECT_EQ(r.exit_code, 2);
}

}  // namespace
