#pragma once
// FUZZ_CHECK(condition, what): an invariant a fuzz target checks on the result of a parser. A
// violation prints the condition and aborts, which libFuzzer (and the replay driver) treat as a
// crash: a finding, with the input saved. Used for the contracts stated in the engine's headers
// (shapes, bounds, error positions), not for anything the engine does not promise.

#include <cstdio>
#include <cstdlib>

#define FUZZ_CHECK(condition, what)                                                           \
  do {                                                                                        \
    if (!(condition)) {                                                                       \
      std::fprintf(stderr, "FUZZ_CHECK failed at %s:%d: %s (%s)\n", __FILE__, __LINE__, what, \
                   #condition);                                                               \
      std::abort();                                                                           \
    }                                                                                         \
  } while (false)
