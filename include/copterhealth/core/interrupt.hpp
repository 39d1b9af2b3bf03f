// Cancellation of long work by a signal. The command-line tool's handlers of SIGINT and SIGTERM
// note the signal; the long loops (a simulation's steps, a log's steps, recorded steps, a
// campaign's flights) call throw_if_interrupted() at every step, so that the exception unwinds
// through the outputs' guards and nothing half-written is left (docs/robustness.md).
#pragma once

#include <stdexcept>

namespace copterhealth {

class Interrupted : public std::runtime_error {
 public:
  explicit Interrupted(int signal);
  int signal() const { return signal_; }

 private:
  int signal_;
};

/// Notes a signal; async-signal-safe (a lock-free atomic store).
void note_interrupt(int signal) noexcept;
/// The signal noted, 0 when none.
int interrupt_signal() noexcept;
/// Throws Interrupted once a signal was noted.
inline void throw_if_interrupted() {
  if (const int signal = interrupt_signal(); signal != 0) throw Interrupted(signal);
}

}  // namespace copterhealth
