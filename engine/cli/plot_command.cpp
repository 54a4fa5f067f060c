#include "cli/plot_command.hpp"

#include <fcntl.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <vector>

#include "cli/exit_codes.hpp"

#ifndef PTSIM_TOOLS_DIR
#error "PTSIM_TOOLS_DIR (the source tree's tools/ directory) must be defined by the build"
#endif

namespace ptsim::cli {

int spawn_and_wait(const std::vector<std::string>& args, int& error) {
  std::vector<char*> argv;
  std::vector<std::string> storage = args;
  for (auto& a : storage) argv.push_back(a.data());
  argv.push_back(nullptr);

  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    error = errno;
    return -1;
  }
  std::cout.flush();
  std::cerr.flush();
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    error = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    return -1;
  }
  if (pid == 0) {  // child: only async-signal-safe calls until execv
    ::close(fds[0]);
    ::execv(argv[0], argv.data());
    const int e = errno;
    ssize_t ignored = ::write(fds[1], &e, sizeof e);
    (void)ignored;
    ::_exit(127);
  }
  ::close(fds[1]);
  int child_errno = 0;
  ssize_t got;
  do {
    got = ::read(fds[0], &child_errno, sizeof child_errno);
  } while (got < 0 && errno == EINTR);
  ::close(fds[0]);

  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      error = errno;
      return -1;
    }
  }
  if (got == static_cast<ssize_t>(sizeof child_errno)) {  // execv failed in the child
    error = child_errno;
    return -1;
  }
  return status;
}

const std::string& default_python() {
  static const std::string path = "/usr/bin/python3";
  return path;
}

const std::string& default_plot_script() {
  static const std::string path = std::string(PTSIM_TOOLS_DIR) + "/ptsim_plot.py";
  return path;
}

std::shared_ptr<PlotCommandOptions> add_plot_command(CLI::App& app) {
  auto options = std::make_shared<PlotCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "plot",
      "Draw the figures of a run file (one PNG per run: state, control, ||x|| and r(t) on log\n"
      "scales, the settling time; a summary for several runs) or of a BM_SettlingAccuracyVsRtol\n"
      "benchmark JSON file (errors and cost against rtol). Runs tools/ptsim_plot.py with\n"
      "/usr/bin/python3 (numpy, h5py, matplotlib).");
  cmd->add_option("input", options->input,
                  "HDF5 run file (ptsim run) or Google Benchmark JSON file; the kind is detected")
      ->required();
  cmd->add_option("-o,--output-dir", options->output_dir,
                  "directory for the figures (created; default: the directory of the input)");
  cmd->add_flag("--pdf", options->pdf, "also write every figure as PDF");
  return options;
}

int run_plot_command(const PlotCommandOptions& options) {
  const std::string& python = options.python.empty() ? default_python() : options.python;
  const std::string& script = options.script.empty() ? default_plot_script() : options.script;
  if (::access(python.c_str(), X_OK) != 0) {
    std::cerr << "ptsim plot: " << python << ": " << std::strerror(errno)
              << " (the plots need /usr/bin/python3 with numpy, h5py and matplotlib: "
                 "bash tools/setup installs them)\n";
    return kExitBadInput;
  }
  if (::access(script.c_str(), R_OK) != 0) {
    std::cerr << "ptsim plot: " << script << ": " << std::strerror(errno)
              << " (the plotting script of the source tree this ptsim was built from)\n";
    return kExitBadInput;
  }

  std::vector<std::string> args = {python, script};
  if (!options.output_dir.empty()) {
    args.push_back("-o");
    args.push_back(options.output_dir);
  }
  if (options.pdf) args.push_back("--pdf");
  args.push_back("--");  // the input is positional even if it starts with '-'
  args.push_back(options.input);

  int error = 0;
  const int status = spawn_and_wait(args, error);
  if (status < 0) {
    std::cerr << "ptsim plot: cannot run " << python << " " << script << ": "
              << std::strerror(error) << "\n";
    return kExitFailure;
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) {
    std::cerr << "ptsim plot: " << script << " was killed by signal " << WTERMSIG(status)
              << "\n";
    return kExitFailure;
  }
  return kExitFailure;
}

}  // namespace ptsim::cli
