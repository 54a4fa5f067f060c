#pragma once
// The provenance every output file stores (/scenario attributes of run and sweep files): the
// scenario text and path, the engine version, the git revision of the build, the creation time
// (UTC, ISO 8601) and the command line. One place for all subcommands that write files.

#include <string>

#include "io/run_file.hpp"

namespace ptsim::cli {

io::RunFileMetadata run_metadata(const std::string& scenario_text, const std::string& scenario_path,
                                 const std::string& command_line);

}  // namespace ptsim::cli
