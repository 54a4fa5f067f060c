#pragma once
// The contract of a ScenarioError (scenario/yaml_reader.hpp), checked by the scenario fuzz targets:
// it names the file, its position is 1-based, what() = "<file>:<line>:<column>: <key path>:
// <message>" (or "<file>: <message>" without a position) and is one printable line.

#include <string>

#include "fuzz_check.hpp"
#include "scenario/yaml_reader.hpp"

namespace {

const char* const kPath = "fuzz.yaml";

inline void check_error(const ptsim::scenario::ScenarioError& e) {
  const std::string what = e.what();
  FUZZ_CHECK(e.file() == kPath, "the error names the file");
  FUZZ_CHECK(what.rfind(std::string(kPath) + ":", 0) == 0, "what() starts with '<file>:'");
  FUZZ_CHECK(!e.message().empty(), "the error has a message");
  for (const unsigned char c : what)
    FUZZ_CHECK(c >= 0x20 && c != 0x7f,
               "what() is one printable line (control characters shown as \\xNN)");
  if (e.line() == 0) {
    FUZZ_CHECK(e.column() == 0, "an error without a line has no column");
  } else {
    FUZZ_CHECK(e.line() >= 1 && e.column() >= 1, "positions are 1-based");
    const std::string prefix = std::string(kPath) + ":" + std::to_string(e.line()) + ":" +
                               std::to_string(e.column()) + ": " + e.key_path() + ": ";
    FUZZ_CHECK(!e.key_path().empty(), "a positioned error has a key path");
    FUZZ_CHECK(what.rfind(prefix, 0) == 0,
               "what() = '<file>:<line>:<column>: <key path>: <message>'");
  }
}

}  // namespace
