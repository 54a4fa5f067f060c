#pragma once
// A last line of defence for commands that read HDF5 files they did not write in this process
// (`replay`, `sweep --resume`): HDF5 1.10 reads some corrupt structures out of bounds (a flipped
// byte in a global heap collection makes H5HG_read copy past its buffer: SIGSEGV, measured with
// the seeded corruptions of tests/cli/corrupt_sweep_file_test.cpp), and no check of ours can
// validate HDF5's internal structures first. After this call a SIGSEGV, SIGBUS or SIGFPE prints
//   "ptsim: fatal signal SIGSEGV while FILE was open: the file is probably corrupt (the HDF5
//    library crashed reading it); every chunk written before stays on disk"
// and exits with kExitFailure, instead of dying by the signal. The handler only calls write()
// and _exit() (async-signal-safe) and runs on its own stack.
#include <string>

namespace ptsim::cli {

void report_fatal_signals_while_open(const std::string& file);

}  // namespace ptsim::cli
