#pragma once
// SIGINT and SIGTERM as a cancellation: the first one sets a flag that the library's
// progress hook reads (the run then stops by throwing Cancelled within ~100 ms, leaving
// every output either complete or untouched) and restores the default action, so that a
// second one ends the process at once.
#include <string>

#include "isoparam/progress.hpp"

namespace isoparam::cli {

/// Installs the handlers (once per process).
void install_signal_handlers();
/// The signal received (SIGINT, SIGTERM), or 0.
int received_signal();
/// Records `sig` as received unless one was (another rank's signal, under mpirun).
void note_signal(int sig);
/// A progress hook that asks to stop once a signal was received.
ProgressHook cancel_on_signal();
/// "SIGINT", "SIGTERM".
std::string signal_name(int sig);
/// The exit status of a run ended by `sig`: 128 + sig (130 for SIGINT, 143 for SIGTERM).
inline int signal_exit_status(int sig) { return 128 + sig; }

}  // namespace isoparam::cli
