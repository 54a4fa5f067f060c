#include "cli/output_guard.hpp"

#include <sys/stat.h>

namespace ptsim::cli {

std::string output_problem(const std::string& output, const std::vector<std::string>& inputs,
                           bool force) {
  struct stat out {};
  if (::stat(output.c_str(), &out) != 0) return "";  // a new file (creation errors come later)
  for (const auto& input : inputs) {
    struct stat in {};
    if (::stat(input.c_str(), &in) == 0 && in.st_dev == out.st_dev && in.st_ino == out.st_ino)
      return output + ": the output is the input file " + input +
             " (refusing to overwrite it; choose another -o)";
  }
  if (!force)
    return output + ": exists (refusing to overwrite it; pass --force to replace it)";
  const std::string conflict = io::hdf5::output_conflict(output, io::hdf5::Existing::replace);
  if (!conflict.empty()) return output + ": " + conflict + " (refusing to replace it)";
  return "";
}

}  // namespace ptsim::cli
