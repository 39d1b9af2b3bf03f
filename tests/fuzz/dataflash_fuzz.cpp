// libFuzzer target: the ArduPilot DataFlash reader (io/dataflash.hpp) and its mapping to a
// recorded flight. Built by CMake with -DCOPTERHEALTH_BUILD_FUZZERS=ON and run by scripts/fuzz.sh
// (docs/robustness.md). Parsing must never crash, hang or throw anything but InputError; every
// format kept must be consistent, and every numeric column must have one value per message.
#include <cstddef>
#include <span>

#include "copterhealth/core/error.hpp"
#include "copterhealth/io/dataflash.hpp"
#include "fuzz_support.hpp"

void copterhealth::fuzz::dataflash(std::string_view bytes) {
  using namespace copterhealth::io;
  try {
    const DataFlashLog log = DataFlashLog::parse(std::as_bytes(std::span(bytes.data(), bytes.size())), "fuzz.bin");
    check(!log.formats().empty(), "a log that parsed has no format");
    check(log.skipped_bytes() <= bytes.size(), "more bytes skipped than read");
    for (const auto& [name, format] : log.formats()) {
      check(format.name == name && !name.empty(), "format kept under another name");
      std::size_t payload = 0;
      for (const char c : format.format) {
        check(dataflash_field_size(c) != 0, "format with an unknown character kept");
        payload += dataflash_field_size(c);
      }
      check(payload + 3 == format.length, "format length does not match its characters");
      for (const auto& column : format.columns) {
        const auto values = log.column(name, column);
        if (values) check(values->size() == log.count(name), "a column without one value per message");
      }
    }
    try {
      const auto flight = read_dataflash_flight(log);
      check(!flight.gps.empty() && !flight.imu.empty(), "a flight without GPS or IMU samples");
    } catch (const copterhealth::InputError&) {
      // a log without the messages a flight needs
    }
  } catch (const copterhealth::InputError&) {
    // refused with a message: the expected outcome for bad input
  }
}

COPTERHEALTH_FUZZ_ENTRY(copterhealth::fuzz::dataflash)
