#pragma once
// The provenance every output file stores (/scenario attributes of run and sweep files): the
// scenario text and path, the engine version, the git revision of the build, the creation time
// (UTC, ISO 8601) and the command line, and the plant's labels (the /plant group). One place for
// all subcommands that write files.

#include <string>

#include "io/run_file.hpp"
#include "scenario/scenario.hpp"

namespace ptsim::cli {

// From the scenario as loaded (its source_text, source_path and labels).
io::RunFileMetadata run_metadata(const scenario::Scenario& scenario, const std::string& command_line);

}  // namespace ptsim::cli
