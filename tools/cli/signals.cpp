#include "signals.hpp"

#include <signal.h>

#include <atomic>

namespace isoparam::cli {

namespace {

// Written by the handler (lock-free, so async-signal-safe), read by the hook.
std::atomic<int> g_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);

extern "C" void on_signal(int sig) {
  int none = 0;
  g_signal.compare_exchange_strong(none, sig);
}

}  // namespace

void install_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;  // a second signal takes the default action: the process ends
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

int received_signal() { return g_signal.load(); }

void note_signal(int sig) {
  int none = 0;
  g_signal.compare_exchange_strong(none, sig);
}

ProgressHook cancel_on_signal() {
  return [](std::string_view, double) { return g_signal.load(std::memory_order_relaxed) == 0; };
}

std::string signal_name(int sig) {
  switch (sig) {
    case SIGINT: return "SIGINT";
    case SIGTERM: return "SIGTERM";
  }
  return "signal " + std::to_string(sig);
}

}  // namespace isoparam::cli
