// Regression replay of a fuzz target without libFuzzer (any compiler, e.g. gcc in CI): calls
// LLVMFuzzerTestOneInput on every regular file of the given directories (not recursive; sorted,
// so runs are reproducible) and on files given directly.
//
// The target itself treats math::InputError as the expected rejection of bad input; anything
// else is a finding and fails the run (exit 1), naming the input:
//  * an escaping exception: reported, and the replay goes on with the next input;
//  * an abort (assertion, FUZZ_CHECK, sanitizer report) or an input running longer than
//    kTimeoutSeconds (a hang, as libFuzzer's -timeout in tools/fuzz; the limit also bounds the
//    memory of a hang that allocates as it loops): the run ends at once;
//  * a fatal signal kills the process; the "replaying <path>" line printed before each input
//    names the culprit.
// A missing path, or no input at all, is an error (exit 2): a replay that ran nothing must not
// pass.

#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstddef>
#include <cstdint>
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
std::string g_current;  // the input being replayed, for the messages of the signal handlers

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
void on_timeout(int) {
  const char what[] = "timeout (hang) after 10 s";
  finding_from_signal(what, sizeof(what) - 1);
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
      alarm(kTimeoutSeconds);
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
