#pragma once
// Runs a shell command and captures its exit code, stdout and stderr (test helper).
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

namespace ptsim::testing {

struct ProcessResult {
  int exit_code = -1;
  std::string out, err;
};

inline std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline ProcessResult run_process(const std::string& command) {
  const std::string base = "/tmp/ptsim_test_" + std::to_string(::getpid()) + "_" +
                           std::to_string(std::rand());
  const std::string full = command + " >" + base + ".out 2>" + base + ".err";
  const int status = std::system(full.c_str());
  ProcessResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = slurp(base + ".out");
  r.err = slurp(base + ".err");
  std::remove((base + ".out").c_str());
  std::remove((base + ".err").c_str());
  return r;
}

#ifdef PTSIM_EXE
// The ptsim program under test (the command test programs define PTSIM_EXE).
inline const std::string kExe = PTSIM_EXE;
#endif

}  // namespace ptsim::testing
