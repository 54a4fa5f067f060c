// End-to-end tests of `ptsim design`: exit codes, the JSON keys promised by the README, and the
// paper's oscillator (Numerical Example: K0 = (1 0), Gd = diag(2, 1)).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "run_process.hpp"

using ptsim::testing::kExe;
using ptsim::testing::run_process;
using ::testing::HasSubstr;

namespace {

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
  // The certificate is that of (P_T, K_T): its labels name those matrices.
  EXPECT_THAT(r.out, HasSubstr("lambda_min(P_T^-1)"));
  EXPECT_THAT(r.out, HasSubstr("lambda_min(Gd P_T^-1 + P_T^-1 Gd^T)"));
  EXPECT_THAT(r.out, HasSubstr("settling-rate error, exported (P_T, K_T)"));
  EXPECT_THAT(r.out, HasSubstr("settling-rate error, simulator coordinates"));
}

// The rows of a printed matrix (the lines after its title), and their tokens between '[' and ']'.
struct PrintedMatrix {
  std::vector<std::string> lines;
  std::vector<std::vector<std::string>> rows;
};
PrintedMatrix printed_matrix(const std::string& out, const std::string& title) {
  PrintedMatrix p;
  std::istringstream in(out.substr(out.find("\n", out.find("\n  " + title + " ") + 1) + 1));
  std::string line;
  while (std::getline(in, line) && line.find('[') != std::string::npos) {
    p.lines.push_back(line);
    std::istringstream cells(line.substr(line.find('[') + 1, line.find(']') - line.find('[') - 1));
    std::vector<std::string> row;
    for (std::string t; cells >> t;) row.push_back(t);
    p.rows.push_back(row);
  }
  return p;
}

// Columns are aligned and never run together (a negative entry next to another used to print as
// "-2-1.8660525e-17"), and rounding noise below the documented threshold prints as 0. Ground
// truth: the JSON output of the same design, whose entries are checked against the text.
TEST(DesignCommand, TextColumnsAreSeparatedAndNoiseIsZero) {
  const std::string args = " design --A '0 1 0; 0 0 1; 0.3 -1 0.5' --B '0; 0; 1' --T 1.5";
  const auto text = run_process(kExe + args);
  const auto json = run_process(kExe + args + " --json");
  ASSERT_EQ(text.exit_code, 0) << text.err;
  ASSERT_EQ(json.exit_code, 0) << json.err;
  const auto j = nlohmann::json::parse(json.out);
  for (const char* name : {"G0", "Gd", "K0", "A0", "X", "KT", "PT"}) {
    const PrintedMatrix printed = printed_matrix(text.out, name);
    const auto& rows = printed.rows;
    const auto& M = j[name];
    ASSERT_EQ(rows.size(), M.size()) << name;
    double largest = 0;
    for (const auto& row : M)
      for (const auto& v : row) largest = std::max(largest, std::abs(v.get<double>()));
    for (std::size_t i = 0; i < rows.size(); ++i) {
      ASSERT_EQ(rows[i].size(), M[i].size()) << name << " row " << i << ": entries ran together";
      for (std::size_t k = 0; k < rows[i].size(); ++k) {
        const double v = M[i][k].get<double>(), shown = std::stod(rows[i][k]);
        // Printed with 8 significant digits: relative 1e-7 (5e-9 rounding, with margin).
        if (std::abs(v) < 1e-12 * largest) {
          EXPECT_EQ(shown, 0.0) << name;
        } else {
          EXPECT_NEAR(shown, v, 1e-7 * std::abs(v)) << name;
        }
      }
    }
    // Aligned: right-aligned columns of a common width make every row equally long.
    for (const auto& line : printed.lines) EXPECT_EQ(line.size(), printed.lines[0].size()) << name;
  }
}

// A pair whose design cannot reach the settling-rate tolerance gets exit 1 and a message with the
// achieved rate error and the conditioning, never "valid": 21 integrators at T = 1 (cond P_T^-1
// 2.1e8 in the exported coordinates xi, rate error 1.5e-8 > 1e-9; ten, the library's chain, are
// certified at 2.9e-11, README; 22 and more fail in the SDP instead). ~3 s per design. Ground
// truth: the certificate in the JSON output.
TEST(DesignCommand, UnreachableRateErrorExitsWithOneAndSaysWhy) {
  std::string A;
  std::string B;
  const int n = 21;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) A += (j == i + 1 ? "1 " : "0 ");
    B += i + 1 < n ? "0; " : "1";
    if (i + 1 < n) A += "; ";
  }
  const std::string args = " design --A '" + A + "' --B '" + B + "' --T 1";
  const auto r = run_process(kExe + args);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_THAT(r.out, HasSubstr("certificate (INVALID)"));
  EXPECT_THAT(r.err, HasSubstr("settling_rate_error = "));
  EXPECT_THAT(r.err, HasSubstr("achieved settling-rate error"));
  EXPECT_THAT(r.err, HasSubstr("cond(P_T^-1) = "));
  const auto j = run_process(kExe + args + " --json");
  EXPECT_EQ(j.exit_code, 1);
  const auto c = nlohmann::json::parse(j.out)["certificate"];
  EXPECT_FALSE(c["valid"].get<bool>());
  EXPECT_GT(c["settling_rate_error"].get<double>(), 1e-9);
}

// The fast-mode plant, which once failed in the SDP at every time scale (CSDP declared the
// ill-conditioned LMI infeasible), is designed and certified (balanced coordinates, see
// prescribed_time_design.hpp). Ground truth: the certificate's own checks in the JSON output.
TEST(DesignCommand, FastModePlantIsCertified) {
  const auto r = run_process(kExe + " design --A '7000 1; -1 6' --B '0; 1' --T 1 --json");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const auto c = nlohmann::json::parse(r.out)["certificate"];
  EXPECT_TRUE(c["valid"].get<bool>());
  EXPECT_LE(c["settling_rate_error_integrated"].get<double>(), 1e-9);
}

// The number after "T ||B K0|| = " in a message ("" if none).
std::string cancellation_in(const std::string& message) {
  const std::string key = "T ||B K0|| = ";
  const auto at = message.find(key);
  if (at == std::string::npos) return "";
  return message.substr(at + key.size(), message.find(' ', at + key.size()) - at - key.size());
}

// The shipped stiff plant at T = 1,000 is certified, but its T ||B K0|| in the simulator's
// coordinates (2.0e8) is beyond the supported range, and `ptsim run` refuses it naming plant.A
// and T (exit 2). `ptsim design` passed it (exit 0; tools/plant_audit.py --random-plants found
// stiff plants, eigenvalue spread 1e3..1e5 at T = 1, certified by design and refused by run);
// now it refuses it by the same rule, with the same reason and number.
TEST(DesignCommand, DesignThatPtsimRunRefusesIsRefusedWithTheSameReason) {
  const auto d =
      run_process(kExe + " design --A '0 1 0; 0 -1 1; 0 0 -1000' --B '0; 0; 1000' --T 1000");
  EXPECT_EQ(d.exit_code, 2) << d.err;
  EXPECT_THAT(d.err, HasSubstr("--A, --T: the feedback's term K0 x cancels"));
  const std::string yaml = "/tmp/ptsim_design_refusal_" + std::to_string(::getpid()) + ".yaml";
  {
    std::ofstream f(yaml);
    f << "name: stiff\nplant:\n  A: [[0, 1, 0], [0, -1, 1], [0, 0, -1000]]\n"
         "  B: [[0], [0], [1000]]\nT: 1000.0\ncontroller: {kind: ct}\n"
         "initial_states: [[1, 0, 0]]\nhorizon: 2000.0\n";
  }
  const auto r = run_process(kExe + " run " + yaml + " -o " + yaml + ".h5 --force");
  std::remove(yaml.c_str());
  std::remove((yaml + ".h5").c_str());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("plant.A, T: the feedback's term K0 x cancels"));
  EXPECT_FALSE(cancellation_in(d.err).empty());
  EXPECT_EQ(cancellation_in(d.err), cancellation_in(r.err));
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
