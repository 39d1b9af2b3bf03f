// libFuzzer entry point for the ULog reader (issue 8). Not built by CMake yet; by hand:
//   clang++-14 -std=c++20 -g -O2 -D_GLIBCXX_ASSERTIONS -fsanitize=fuzzer,address,undefined \
//       -fno-sanitize-recover=all -I include tests/fuzz/ulog_fuzz.cpp src/io/ulog*.cpp \
//       src/io/text_file.cpp src/core/error.cpp -o /tmp/ulog_fuzz
//   /tmp/ulog_fuzz -max_total_time=60 -max_len=131072 CORPUS_DIR   (seed: a few real .ulg files)
// Keep -D_GLIBCXX_ASSERTIONS: it turns reads of empty optionals into crashes (docs/ulog.md).
// Parsing must never crash, hang or throw anything but InputError; reading every decoded field
// back must stay in bounds.
#include <cstddef>
#include <cstdint>
#include <span>
#include <sstream>

#include "copterhealth/core/error.hpp"
#include "copterhealth/io/ulog.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using copterhealth::io::ULog;
  try {
    const ULog log = ULog::parse(std::as_bytes(std::span(data, size)), "fuzz.ulg");
    for (const auto& [key, value] : log.info()) (void)value.text();
    for (const auto& [key, value] : log.parameters()) (void)value.number();
    std::size_t series_read = 0;
    for (const auto& subscription : log.subscriptions()) {
      const auto names = log.field_names(subscription.topic, subscription.instance);
      for (std::size_t i = 0; i < names.size() && series_read < 64; ++i, ++series_read)
        (void)log.series(subscription.topic, subscription.instance, names[i]);
      (void)log.series(subscription.topic, subscription.instance, "a[1].b");  // paths that may not exist
      if (subscription.samples > 0 && series_read < 64) {
        std::ostringstream csv;
        copterhealth::io::write_ulog_csv(log, subscription, csv);
      }
    }
  } catch (const copterhealth::InputError&) {
    // refused with a message: the expected outcome for bad input
  }
  return 0;
}
