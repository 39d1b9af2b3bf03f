#include "copterhealth/core/interrupt.hpp"

#include <atomic>
#include <csignal>
#include <cstring>
#include <string>

namespace copterhealth {
namespace {

std::atomic<int> noted{0};
static_assert(std::atomic<int>::is_always_lock_free, "a signal handler may store only lock-free atomics");

}  // namespace

Interrupted::Interrupted(int signal)
    : std::runtime_error(std::string("interrupted by ") + (signal == SIGINT ? "SIGINT" : signal == SIGTERM ? "SIGTERM" : "signal " + std::to_string(signal))),
      signal_(signal) {}

void note_interrupt(int signal) noexcept { noted.store(signal, std::memory_order_relaxed); }

int interrupt_signal() noexcept { return noted.load(std::memory_order_relaxed); }

}  // namespace copterhealth
