#include "cli/run_metadata.hpp"

#include <ctime>

#include "ptsim_git_revision.hpp"

namespace ptsim::cli {

io::RunFileMetadata run_metadata(const scenario::Scenario& scenario, const std::string& command_line) {
  const std::time_t now = std::time(nullptr);
  char utc[32];
  std::strftime(utc, sizeof utc, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  io::RunFileMetadata meta;
  meta.scenario_text = scenario.source_text;
  meta.scenario_path = scenario.source_path;
  meta.engine_version = PTSIM_VERSION;
  meta.git_revision = PTSIM_GIT_REVISION;
  meta.created_utc = utc;
  meta.command_line = command_line;
  meta.plant_labels = scenario.labels;
  return meta;
}

}  // namespace ptsim::cli
