// Little-endian byte strings for ULog files written by hand in tests (header and message layouts
// of the PX4 User Guide page "ULog File Format").
#pragma once

#include <cstdint>
#include <cstring>
#include <array>
#include <span>
#include <string>

#include "copterhealth/io/ulog.hpp"

namespace copterhealth::test_support {

/// `value` as `bytes` little-endian bytes.
inline std::string le(std::uint64_t value, std::size_t bytes) {
  std::string out;
  for (std::size_t i = 0; i < bytes; ++i) out += static_cast<char>((value >> (8 * i)) & 0xFF);
  return out;
}
inline std::string f32(float value) {
  std::uint32_t bits;
  std::memcpy(&bits, &value, 4);
  return le(bits, 4);
}
inline std::string f64(double value) {
  std::uint64_t bits;
  std::memcpy(&bits, &value, 8);
  return le(bits, 8);
}

/// Writes ULog bytes message by message, as the PX4 logger lays them out.
class ULogWriter {
 public:
  explicit ULogWriter(std::uint8_t version = 1, std::uint64_t start_us = 1'000'000) {
    bytes_ = std::string("\x55\x4c\x6f\x67\x01\x12\x35", 7) + char(version) + le(start_us, 8);
  }
  ULogWriter& message(char type, const std::string& payload) {
    bytes_ += le(payload.size(), 2) + type + payload;
    return *this;
  }
  ULogWriter& flag_bits(std::uint8_t compat0, std::uint8_t incompat0, std::array<std::uint64_t, 3> offsets = {}) {
    std::string payload(16, '\0');
    payload[0] = char(compat0);
    payload[8] = char(incompat0);
    for (auto offset : offsets) payload += le(offset, 8);
    return message('B', payload);
  }
  ULogWriter& format(const std::string& text) { return message('F', text); }
  static std::string key_value(const std::string& key, const std::string& value) {
    return char(key.size()) + key + value;
  }
  ULogWriter& info(const std::string& key, const std::string& value) { return message('I', key_value(key, value)); }
  ULogWriter& multi(bool continued, const std::string& key, const std::string& value) {
    return message('M', char(continued) + key_value(key, value));
  }
  ULogWriter& parameter(const std::string& key, const std::string& value) { return message('P', key_value(key, value)); }
  ULogWriter& default_parameter(std::uint8_t types, const std::string& key, const std::string& value) {
    return message('Q', char(types) + key_value(key, value));
  }
  ULogWriter& subscribe(std::uint8_t multi_id, std::uint16_t msg_id, const std::string& name) {
    return message('A', char(multi_id) + le(msg_id, 2) + name);
  }
  ULogWriter& unsubscribe(std::uint16_t msg_id) { return message('R', le(msg_id, 2)); }
  ULogWriter& data(std::uint16_t msg_id, const std::string& payload) { return message('D', le(msg_id, 2) + payload); }
  ULogWriter& log(char level, std::uint64_t timestamp, const std::string& text) {
    return message('L', level + le(timestamp, 8) + text);
  }
  ULogWriter& tagged(char level, std::uint16_t tag, std::uint64_t timestamp, const std::string& text) {
    return message('C', level + le(tag, 2) + le(timestamp, 8) + text);
  }
  ULogWriter& sync() { return message('S', std::string("\x2f\x73\x13\x20\x25\x0c\xbb\x12", 8)); }
  ULogWriter& dropout(std::uint16_t ms) { return message('O', le(ms, 2)); }
  ULogWriter& raw(const std::string& bytes) {
    bytes_ += bytes;
    return *this;
  }
  std::size_t size() const { return bytes_.size(); }
  const std::string& bytes() const { return bytes_; }
  io::ULog parse() const { return parse_bytes(bytes_); }

  static io::ULog parse_bytes(const std::string& bytes, const std::string& name = "test.ulg") {
    return io::ULog::parse(std::as_bytes(std::span(bytes.data(), bytes.size())), name);
  }

 private:
  std::string bytes_;
};

}  // namespace copterhealth::test_support
