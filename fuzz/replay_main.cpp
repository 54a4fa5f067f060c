// Regression replay of a fuzz target without libFuzzer (any compiler, e.g. gcc in CI): calls
// LLVMFuzzerTestOneInput on every regular file of the given directories (not recursive; sorted,
// so runs are reproducible) and on files given directly.
//
// The target itself treats math::InputError as the expected rejection of bad input; anything
// else is a finding and fails the run (exit 1), naming the input:
//  * an escaping exception: reported, and the replay goes on with the next input;
//  * an abort (assertion, FUZZ_CHECK, sanitizer report) or an input running longer than
//    kTimeoutSeconds (a hang, as libFuzzer's -timeout in tools/fuzz; the limit also bounds the
//    memory of a hang that allocates as it loops): the run ends at once. The environment variable
//    PTSIM_REPLAY_TIMEOUT_SECONDS (an integer >= 1) replaces the limit: the self-test of a hang
//    sets 1 s, so that proving the limit works does not cost 10 s of busy loop in every suite;
//  * a fatal signal kills the process; the "replaying <path>" line printed before each input
//    names the culprit.
// A missing path, or no input at all, is an error (exit 2): a replay that ran nothing must not
// pass.

#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

namespace fs = std::filesystem;

// A legitimate input takes well under 0.1 s even in the sanitized Debug build.
constexpr unsigned kTimeoutSeconds = 10;
std::string g_current;
// "timeout (hang) after N s", written by the SIGALRM handler (built before any input runs: a
// signal handler may not format).
std::string g_timeout_message;  // the input being replayed, for the messages of the signal handlers

// Ends the run from a signal handler with "FINDING: <what> on <input>" and exit code 1. Only
// async-signal-safe calls: write(2) and _exit(2).
[[noreturn]] void finding_from_signal(const char* what, std::size_t what_size) {
  ssize_t ignored = write(STDERR_FILENO, "FINDING: ", 9);
  ignored = write(STDERR_FILENO, what, what_size);
  ignored = write(STDERR_FILENO, " on ", 4);
  ignored = write(STDERR_FILENO, g_current.c_str(), g_current.size());
  ignored = write(STDERR_FILENO, "\n", 1);
  (void)ignored;
  _exit(1);
}
void on_timeout(int) { finding_from_signal(g_timeout_message.c_str(), g_timeout_message.size()); }

// The hang limit: kTimeoutSeconds unless PTSIM_REPLAY_TIMEOUT_SECONDS gives another; anything but
// an integer >= 1 there is an error (exit 2) rather than a silently unbounded or default run.
bool timeout_seconds(unsigned& seconds) {
  seconds = kTimeoutSeconds;
  const char* text = std::getenv("PTSIM_REPLAY_TIMEOUT_SECONDS");
  if (text == nullptr) return true;
  char* end = nullptr;
  const long value = std::strtol(text, &end, 10);
  if (end == text || *end != '\0' || value < 1 || value > 86400) {
    std::cerr << "error: PTSIM_REPLAY_TIMEOUT_SECONDS is '" << text
              << "': expected an integer number of seconds from 1 to 86400\n";
    return false;
  }
  seconds = static_cast<unsigned>(value);
  return true;
}
// abort() (a failed assertion or FUZZ_CHECK, std::terminate, a sanitizer with abort_on_error=1)
// becomes exit code 1 as well, which CTest's WILL_FAIL can invert for the self-test; a fatal
// signal such as SIGSEGV is left to the sanitizers' own handlers and fails the run anyway.
void on_abort(int) {
  const char what[] = "abort (crash)";
  finding_from_signal(what, sizeof(what) - 1);
}

std::vector<fs::path> inputs_of(const fs::path& p) {
  std::vector<fs::path> files;
  if (fs::is_directory(p)) {
    for (const auto& entry : fs::directory_iterator(p))
      if (entry.is_regular_file()) files.push_back(entry.path());
    std::sort(files.begin(), files.end());
  } else if (fs::is_regular_file(p)) {
    files.push_back(p);
  }
  return files;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: " << argv[0] << " DIR_OR_FILE...\n";
    return 2;
  }
  unsigned timeout = 0;
  if (!timeout_seconds(timeout)) return 2;
  g_timeout_message = "timeout (hang) after " + std::to_string(timeout) + " s";
  std::signal(SIGALRM, on_timeout);
  std::signal(SIGABRT, on_abort);
  std::size_t replayed = 0, failed = 0;
  for (int a = 1; a < argc; ++a) {
    if (!fs::exists(argv[a])) {
      std::cerr << "error: " << argv[a] << " does not exist\n";
      return 2;
    }
    for (const auto& file : inputs_of(argv[a])) {
      std::ifstream in(file, std::ios::binary);
      const std::vector<char> bytes{std::istreambuf_iterator<char>(in),
                                    std::istreambuf_iterator<char>()};
      std::cerr << "replaying " << file.string() << " (" << bytes.size() << " bytes)" << std::endl;
      g_current = file.string();
      alarm(timeout);
      try {
        // data() of an empty vector may be null; libFuzzer passes a valid pointer: do the same.
        static const std::uint8_t kNothing = 0;
        const auto* data = reinterpret_cast<const std::uint8_t*>(bytes.data());
        LLVMFuzzerTestOneInput(bytes.empty() ? &kNothing : data, bytes.size());
      } catch (const std::exception& e) {
        std::cerr << "FINDING: " << file.string() << ": uncaught exception: " << e.what() << "\n";
        ++failed;
      } catch (...) {
        std::cerr << "FINDING: " << file.string() << ": uncaught exception of unknown type\n";
        ++failed;
      }
      alarm(0);
      ++replayed;
    }
  }
  std::cerr << replayed << " inputs replayed, " << failed << " failed\n";
  if (replayed == 0) return 2;
  return failed == 0 ? 0 : 1;
}
