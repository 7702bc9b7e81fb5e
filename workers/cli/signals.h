// SIGINT/SIGTERM for every long-running or waiting command (docs/orchestration.md,
// "Stopping"). A signal sets a flag that the command's loop polls; a watchdog
// thread ends the process if the command has not returned within a grace time
// after the signal, or after a deadline the command set for itself, whatever
// it is blocked in (DDS discovery or a security handshake, deleting a
// participant, a SQLite busy wait). Nothing a process must keep is lost by
// that exit: the ledger commits every change as it happens and a worker's
// results wait in its on-disk outbox.
#pragma once

#include <atomic>
#include <chrono>

namespace tom::workers {

// How long a command may take to finish after a signal or its deadline.
constexpr std::chrono::milliseconds kStopGrace{800};

// Installs SIGINT and SIGTERM handlers that set stop_requested() and starts
// the watchdog (both once per process; later calls only change the code).
// If the process is still alive kStopGrace after the first signal, the
// watchdog writes "tomsweep: still busy 0.8 s after SIGTERM; exiting" to
// stderr and calls _exit(exit_code). Thread-safe.
void install_stop_signals(int exit_code);

// The flag the handlers set; poll it. Lives for the whole process.
const std::atomic<bool>& stop_requested();

// A descriptor that turns readable at the first stop signal and stays so (the
// handlers write to a pipe nobody reads), for a thread that waits in poll(2)
// instead of polling stop_requested(); -1 before install_stop_signals(). Do
// not read or close it. Thread-safe.
int stop_fd();

// The first signal received (SIGINT or SIGTERM), 0 if none.
int stop_signal();

// Arms the watchdog to _exit(exit_code) at `deadline` if the process is still
// alive then, e.g. a command's own time limit plus kStopGrace; a later call
// replaces the deadline. install_stop_signals() must have been called.
// `what` (a string literal, kept) goes into the message on stderr.
// Thread-safe.
void exit_at(std::chrono::steady_clock::time_point deadline, int exit_code, const char* what);

}  // namespace tom::workers
