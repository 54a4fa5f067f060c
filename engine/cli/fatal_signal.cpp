#include "cli/fatal_signal.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <vector>

#include "cli/exit_codes.hpp"

namespace ptsim::cli {
namespace {

// The message, formatted before any signal (a handler must not allocate).
char g_message[2048];
std::size_t g_message_size = 0;

extern "C" void on_fatal_signal(int sig) {
  const char* name = sig == SIGSEGV ? "SIGSEGV" : sig == SIGBUS ? "SIGBUS" : "SIGFPE";
  const char prefix[] = "ptsim: fatal signal ";
  ssize_t ignored = ::write(2, prefix, sizeof prefix - 1);
  ignored = ::write(2, name, std::strlen(name));
  ignored = ::write(2, g_message, g_message_size);
  (void)ignored;
  ::_exit(kExitFailure);
}

}  // namespace

void report_fatal_signals_while_open(const std::string& file) {
  const std::string text = " while " + file +
                           " was open: the file is probably corrupt (the HDF5 library crashed "
                           "reading it); every chunk written before stays on disk\n";
  g_message_size = std::min(text.size(), sizeof g_message);
  std::memcpy(g_message, text.data(), g_message_size);
  static std::vector<char> stack(1 << 16);  // the handler's own stack
  stack_t ss{};
  ss.ss_sp = stack.data();
  ss.ss_size = stack.size();
  ::sigaltstack(&ss, nullptr);
  struct sigaction sa {};
  sa.sa_handler = on_fatal_signal;
  sa.sa_flags = SA_ONSTACK;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGSEGV, SIGBUS, SIGFPE}) ::sigaction(sig, &sa, nullptr);
}

}  // namespace ptsim::cli
