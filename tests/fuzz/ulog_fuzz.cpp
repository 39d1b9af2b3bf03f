// libFuzzer target: the ULog reader (io/ulog.hpp). Built by CMake with
// -DCOPTERHEALTH_BUILD_FUZZERS=ON and run by scripts/fuzz.sh (docs/robustness.md); keep
// -D_GLIBCXX_ASSERTIONS there: it turns reads of empty optionals into crashes (docs/ulog.md).
// Parsing must never crash, hang or throw anything but InputError; reading every decoded field
// back must stay in bounds.
#include <cstddef>
#include <span>
#include <sstream>

#include "copterhealth/core/error.hpp"
#include "copterhealth/io/ulog.hpp"
#include "fuzz_support.hpp"

void copterhealth::fuzz::ulog(std::string_view bytes) {
  using copterhealth::io::ULog;
  try {
    const ULog log = ULog::parse(std::as_bytes(std::span(bytes.data(), bytes.size())), "fuzz.ulg");
    for (const auto& [key, value] : log.info()) (void)value.text();
    for (const auto& [key, value] : log.parameters()) (void)value.number();
    std::size_t series_read = 0;
    for (const auto& subscription : log.subscriptions()) {
      const auto names = log.field_names(subscription.topic, subscription.instance);
      for (std::size_t i = 0; i < names.size() && series_read < 64; ++i, ++series_read) {
        const auto series = log.series(subscription.topic, subscription.instance, names[i]);
        if (series) check(series->timestamps.size() == series->values.size(), "series timestamps and values differ");
      }
      (void)log.series(subscription.topic, subscription.instance, "a[1].b");  // paths that may not exist
      if (subscription.samples > 0 && series_read < 64) {
        std::ostringstream csv;
        copterhealth::io::write_ulog_csv(log, subscription, csv);
      }
    }
  } catch (const copterhealth::InputError&) {
    // refused with a message: the expected outcome for bad input
  }
}

COPTERHEALTH_FUZZ_ENTRY(copterhealth::fuzz::ulog)
