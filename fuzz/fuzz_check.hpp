#pragma once
// FUZZ_CHECK(condition, what): an invariant a fuzz target checks on the result of a parser. A
// violation prints the condition and aborts, which libFuzzer (and the replay driver) treat as a
// crash: a finding, with the input saved. Used for the contracts stated in the engine's headers
// (shapes, bounds, error positions), not for anything the engine does not promise.
//
// skip_known_findings(): true when PTSIM_FUZZ_SKIP_KNOWN=1 is in the environment. The targets then
// skip the inputs of known findings that are still open (fuzz/README.md), so that a long run can
// look past them. tools/fuzz does not set it by default and the regression replay never does:
// there the known findings fail, as they should until the engine fixes them.

#include <cstdio>
#include <cstdlib>
#include <string>

inline bool skip_known_findings() {
  static const bool skip = [] {
    const char* v = std::getenv("PTSIM_FUZZ_SKIP_KNOWN");
    return v != nullptr && std::string(v) == "1";
  }();
  return skip;
}

#define FUZZ_CHECK(condition, what)                                                           \
  do {                                                                                        \
    if (!(condition)) {                                                                       \
      std::fprintf(stderr, "FUZZ_CHECK failed at %s:%d: %s (%s)\n", __FILE__, __LINE__, what, \
                   #condition);                                                               \
      std::abort();                                                                           \
    }                                                                                         \
  } while (false)
