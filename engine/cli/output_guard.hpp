#pragma once
// Checks on a subcommand's output path, made before any work (exit 2 when they fail):
//  * the output is none of the inputs (the same file by device and inode, so `-o ./in.h5` or a
//    hard link of the input is caught as well as the identical spelling);
//  * an existing output is replaced only with --force (a sweep file is continued with --resume);
//  * an output that another process has open for writing (HDF5's lock) is never replaced.
// The files themselves are written under a temporary name and published by a rename
// (io::hdf5::File::create), so these checks are the early, friendly half of the protection.

#include <string>
#include <vector>

#include "io/hdf5_file.hpp"

namespace ptsim::cli {

// "" if `output` may be written, else the message (naming the file and what to do).
std::string output_problem(const std::string& output, const std::vector<std::string>& inputs,
                           bool force);

// How the file is created once output_problem() passed.
inline io::hdf5::Existing existing_policy(bool force) {
  return force ? io::hdf5::Existing::replace : io::hdf5::Existing::refuse;
}

}  // namespace ptsim::cli
