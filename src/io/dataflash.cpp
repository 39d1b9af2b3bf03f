#include "copterhealth/io/dataflash.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>

#include "copterhealth/core/error.hpp"

namespace copterhealth::io {

std::size_t dataflash_field_size(char format) {
  switch (format) {
    case 'b': case 'B': case 'M': return 1;
    case 'h': case 'H': case 'c': case 'C': return 2;
    case 'i': case 'I': case 'e': case 'E': case 'L': case 'f': case 'n': return 4;
    case 'd': case 'q': case 'Q': return 8;
    case 'N': return 16;
    case 'Z': case 'a': return 64;
    default: return 0;
  }
}

namespace {

constexpr std::uint8_t kHead1 = 0xA3, kHead2 = 0x95, kFmtType = 128;
constexpr std::size_t kFmtLength = 89;

template <class T>
T load(const std::byte* p) {
  T value;
  std::memcpy(&value, p, sizeof(T));
  return value;
}

std::string text(const std::byte* p, std::size_t n) {
  std::string s(reinterpret_cast<const char*>(p), n);
  return s.substr(0, s.find('\0'));
}

/// One field as a double: NaN for text and arrays.
double value_of(char format, const std::byte* p) {
  switch (format) {
    case 'b': return load<std::int8_t>(p);
    case 'B': case 'M': return load<std::uint8_t>(p);
    case 'h': return load<std::int16_t>(p);
    case 'H': return load<std::uint16_t>(p);
    case 'i': return load<std::int32_t>(p);
    case 'I': return load<std::uint32_t>(p);
    case 'f': return load<float>(p);
    case 'd': return load<double>(p);
    case 'q': return static_cast<double>(load<std::int64_t>(p));
    case 'Q': return static_cast<double>(load<std::uint64_t>(p));
    case 'c': return load<std::int16_t>(p) / 100.0;
    case 'C': return load<std::uint16_t>(p) / 100.0;
    case 'e': return load<std::int32_t>(p) / 100.0;
    case 'E': return load<std::uint32_t>(p) / 100.0;
    case 'L': return load<std::int32_t>(p) * 1e-7;
    default: return std::numeric_limits<double>::quiet_NaN();
  }
}

std::vector<std::string> split_columns(const std::string& columns) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= columns.size()) {
    const auto comma = columns.find(',', start);
    out.push_back(columns.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

}  // namespace

DataFlashLog DataFlashLog::read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "cannot open file for reading");
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse(std::as_bytes(std::span(bytes.data(), bytes.size())), path);
}

DataFlashLog DataFlashLog::parse(std::span<const std::byte> bytes, std::string source_name) {
  DataFlashLog log;
  log.source_name_ = std::move(source_name);
  std::map<std::uint8_t, DataFlashFormat> by_type;
  std::size_t i = 0;
  const std::size_t n = bytes.size();
  while (i + 3 <= n) {
    if (static_cast<std::uint8_t>(bytes[i]) != kHead1 || static_cast<std::uint8_t>(bytes[i + 1]) != kHead2) {
      ++log.skipped_bytes_;
      ++i;
      continue;
    }
    const auto type = static_cast<std::uint8_t>(bytes[i + 2]);
    if (type == kFmtType) {
      if (i + kFmtLength > n) break;  // cut at the end
      const std::byte* p = bytes.data() + i + 3;
      DataFlashFormat format;
      format.type = static_cast<std::uint8_t>(p[0]);
      format.length = static_cast<std::uint8_t>(p[1]);
      format.name = text(p + 2, 4);
      format.format = text(p + 6, 16);
      format.columns = split_columns(text(p + 22, 64));
      std::size_t payload = 0;
      bool known = true;
      for (char c : format.format) {
        known &= dataflash_field_size(c) != 0;
        payload += dataflash_field_size(c);
      }
      // A format is used only when its characters are known and add up to its length.
      if (known && payload + 3 == format.length && !format.name.empty()) {
        by_type[format.type] = format;
        log.formats_[format.name] = format;
      }
      i += kFmtLength;
      continue;
    }
    const auto it = by_type.find(type);
    if (it == by_type.end()) {
      ++log.skipped_bytes_;
      ++i;
      continue;
    }
    const DataFlashFormat& format = it->second;
    if (i + format.length > n) break;  // cut at the end: dropped
    const std::byte* p = bytes.data() + i + 3;
    std::vector<double> row;
    row.reserve(format.format.size());
    for (char c : format.format) {
      row.push_back(value_of(c, p));
      p += dataflash_field_size(c);
    }
    log.rows_[format.name].push_back(std::move(row));
    i += format.length;
  }
  if (log.formats_.empty()) throw InputError(log.source_name_, 0, "", "no DataFlash FMT message: not an ArduPilot .bin log");
  return log;
}

std::size_t DataFlashLog::count(const std::string& name) const {
  const auto it = rows_.find(name);
  return it == rows_.end() ? 0 : it->second.size();
}

std::optional<std::vector<double>> DataFlashLog::column(const std::string& name, const std::string& column) const {
  const auto format = formats_.find(name);
  if (format == formats_.end()) return std::nullopt;
  std::size_t index = 0;
  while (index < format->second.columns.size() && format->second.columns[index] != column) ++index;
  if (index >= format->second.columns.size() || index >= format->second.format.size()) return std::nullopt;
  const char c = format->second.format[index];
  if (c == 'n' || c == 'N' || c == 'Z' || c == 'a') return std::nullopt;
  std::vector<double> values;
  const auto rows = rows_.find(name);
  if (rows != rows_.end())
    for (const auto& row : rows->second) values.push_back(row[index]);
  return values;
}

}  // namespace copterhealth::io
