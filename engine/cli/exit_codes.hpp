#pragma once
// Exit codes of every ptsim subcommand.
namespace ptsim::cli {
constexpr int kExitSuccess = 0;
constexpr int kExitFailure = 1;    // the computation failed (solver failure, invalid certificate, ...)
constexpr int kExitBadInput = 2;   // the input was malformed; the message says which field and why
}  // namespace ptsim::cli
