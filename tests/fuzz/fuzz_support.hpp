// The libFuzzer targets of tests/fuzz/ (built with -DCOPTERHEALTH_BUILD_FUZZERS=ON, run by
// scripts/fuzz.sh; docs/robustness.md). Each target is a function that feeds the bytes to a real
// parsing entry point of io/ and checks what the parser promises. An InputError is the expected
// outcome for bad input and is swallowed; anything else escaping (another exception, a failed
// check, a crash, a sanitizer report) is a bug. The same functions replay the committed corpora
// and crash inputs in the normal test suite (tests/io/fuzz_regression_test.cpp), where the
// sources are compiled with COPTERHEALTH_FUZZ_NO_MAIN.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>

namespace copterhealth::fuzz {

void ulog(std::string_view bytes);
void csv(std::string_view bytes);
void recorded_flight(std::string_view bytes);
void scenario(std::string_view bytes);
void model_json(std::string_view bytes);
void mixture_json(std::string_view bytes);
void dataflash(std::string_view bytes);

/// A broken promise of a parser: thrown (uncaught, libFuzzer reports it as a crash).
inline void check(bool condition, const char* what) {
  if (!condition) throw std::logic_error(std::string("fuzz check failed: ") + what);
}

}  // namespace copterhealth::fuzz

#ifdef COPTERHEALTH_FUZZ_NO_MAIN
#define COPTERHEALTH_FUZZ_ENTRY(function)
#else
#define COPTERHEALTH_FUZZ_ENTRY(function)                                                  \
  extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {      \
    function(std::string_view(reinterpret_cast<const char*>(data), size));                 \
    return 0;                                                                              \
  }
#endif
