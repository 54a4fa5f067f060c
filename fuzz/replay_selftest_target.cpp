// A stand-in fuzz target for the replay driver's self-test (fuzz/CMakeLists.txt): it behaves like
// the real targets on InputError and misbehaves on purpose on three inputs, so that the tests
// fuzz_replay_selftest_{throw,abort,hang} (WILL_FAIL) prove that replay_main.cpp fails a run in
// which a target lets a non-InputError exception escape, crashes or hangs. Never linked with
// libFuzzer.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "math/linalg.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    if (text.rfind("input_error", 0) == 0) throw ptsim::math::InputError("rejected, as expected");
    if (text.rfind("throw", 0) == 0)
      throw std::runtime_error("an exception that is not an InputError");
    if (text.rfind("abort", 0) == 0) std::abort();
    if (text.rfind("hang", 0) == 0)
      for (volatile bool forever = true; forever;) {
      }
  } catch (const ptsim::math::InputError&) {
    // expected outcome of bad input, as in the real targets
  }
  return 0;
}
