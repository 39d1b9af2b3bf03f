// PX4 ULog reader. [spec ...] tags cite the PX4 User Guide page "ULog File Format"
// (https://docs.px4.io/main/en/dev_log/ulog_file_format.html): [spec 'X'] is its description of
// message type 'X', [spec parsers] its "Requirements for Parsers". Decisions are explained in
// docs/ulog.md.
#include "copterhealth/io/ulog.hpp"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cstring>
#include <limits>
#include <ostream>
#include <set>
#include <unordered_map>

#include "copterhealth/core/error.hpp"
#include "copterhealth/io/text_file.hpp"

namespace copterhealth::io {
namespace {

constexpr std::size_t kHeaderSize = 16;
constexpr std::array<std::uint8_t, 7> kMagic = {0x55, 0x4C, 0x6F, 0x67, 0x01, 0x12, 0x35};
constexpr std::array<std::uint8_t, 8> kSyncMagic = {0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12};
constexpr std::size_t kMessageHeaderSize = 3;  // uint16_t msg_size; uint8_t msg_type
constexpr std::uint8_t kIncompatDataAppended = 0x01;  // bit 0 of incompat_flags[0]
// A 'D' payload is at most 65535 bytes, 2 of them the msg_id: no format larger than this can be
// logged, so resolution stops there, which also bounds every multiplication below.
constexpr std::uint64_t kMaxFormatSize = 65535;
// Nesting in PX4 is at most a few levels; this bounds the recursion on hostile input.
constexpr int kMaxNestingDepth = 32;
// Bound on the characters of all flattened field names of one format, so that listing the
// fields of a hostile format (long names nested in arrays) cannot exhaust memory.
constexpr std::uint64_t kMaxFlattenedNameChars = 16u << 20;

std::uint64_t load_unsigned(const std::byte* p, std::size_t n) {
  std::uint64_t value = 0;
  for (std::size_t i = 0; i < n; ++i) value |= std::uint64_t(std::to_integer<std::uint8_t>(p[i])) << (8 * i);
  return value;
}

std::int64_t load_signed(const std::byte* p, std::size_t n) {
  const std::uint64_t raw = load_unsigned(p, n);
  if (n == 8) return std::bit_cast<std::int64_t>(raw);
  const std::uint64_t sign = std::uint64_t{1} << (8 * n - 1);
  return static_cast<std::int64_t>(raw ^ sign) - static_cast<std::int64_t>(sign);
}

double load_number(ULogType type, const std::byte* p) {
  switch (type) {
    case ULogType::Int8: return double(load_signed(p, 1));
    case ULogType::Int16: return double(load_signed(p, 2));
    case ULogType::Int32: return double(load_signed(p, 4));
    case ULogType::Int64: return double(load_signed(p, 8));
    case ULogType::UInt8:
    case ULogType::Bool:
    case ULogType::Char: return double(load_unsigned(p, 1));
    case ULogType::UInt16: return double(load_unsigned(p, 2));
    case ULogType::UInt32: return double(load_unsigned(p, 4));
    case ULogType::UInt64: return double(load_unsigned(p, 8));
    case ULogType::Float: return double(std::bit_cast<float>(std::uint32_t(load_unsigned(p, 4))));
    case ULogType::Double: return std::bit_cast<double>(load_unsigned(p, 8));
    case ULogType::Nested: break;
  }
  return 0.0;
}

bool is_signed_integer(ULogType t) {
  return t == ULogType::Int8 || t == ULogType::Int16 || t == ULogType::Int32 || t == ULogType::Int64;
}
bool is_floating(ULogType t) { return t == ULogType::Float || t == ULogType::Double; }

std::string integer_text(std::int64_t v) { return std::to_string(v); }
std::string integer_text(std::uint64_t v) { return std::to_string(v); }

/// Exact text of one basic value: integers in full, floating point shortest round-trip, NaN empty.
std::string value_text(ULogType type, const std::byte* p) {
  if (is_signed_integer(type)) return integer_text(load_signed(p, ulog_type_size(type)));
  if (!is_floating(type)) return integer_text(load_unsigned(p, ulog_type_size(type)));
  const double value = load_number(type, p);
  return value != value ? std::string() : format_number(value);
}

std::string hex_bytes(std::string_view bytes) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string text;
  for (const char c : bytes) {
    const auto b = static_cast<unsigned char>(c);
    text += kDigits[b >> 4];
    text += kDigits[b & 15];
  }
  return text;
}

std::string byte_at(std::size_t offset) { return "byte " + std::to_string(offset) + ": "; }

/// "float[3]" -> ("float", 3, true); "float" -> ("float", 1, false). nullopt when malformed.
struct TypeSpec {
  std::string_view base;
  std::uint32_t count = 1;
  bool is_array = false;
};
std::optional<TypeSpec> parse_type(std::string_view text) {
  TypeSpec spec;
  const auto open = text.find('[');
  if (open == std::string_view::npos) {
    spec.base = text;
  } else {
    if (text.back() != ']' || open + 2 > text.size() - 1) return std::nullopt;
    const std::string_view digits = text.substr(open + 1, text.size() - open - 2);
    unsigned long count = 0;
    const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), count);
    if (error != std::errc() || end != digits.data() + digits.size() || count == 0 || count > kMaxFormatSize)
      return std::nullopt;
    spec.base = text.substr(0, open);
    spec.count = static_cast<std::uint32_t>(count);
    spec.is_array = true;
  }
  if (spec.base.empty()) return std::nullopt;
  return spec;
}

ULogValue decode_value(std::string type, std::string bytes) {
  ULogValue result;
  result.type = std::move(type);
  result.bytes = std::move(bytes);
  const auto spec = parse_type(result.type);
  if (!spec) return result;
  const ULogType base = ulog_type_from_name(spec->base);
  if (base == ULogType::Char) {
    result.value = result.bytes;
  } else if (base != ULogType::Nested && !spec->is_array && result.bytes.size() == ulog_type_size(base)) {
    const auto* p = reinterpret_cast<const std::byte*>(result.bytes.data());
    if (is_signed_integer(base))
      result.value = load_signed(p, ulog_type_size(base));
    else if (is_floating(base))
      result.value = load_number(base, p);
    else
      result.value = load_unsigned(p, ulog_type_size(base));
  }
  return result;
}

std::string_view trim(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\n' || text.front() == '\0')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\n' || text.back() == '\0')) text.remove_suffix(1);
  return text;
}

/// Σ_{i<n} (number of decimal digits of i): the characters the indices of "x[i]" take.
std::uint64_t index_digits(std::uint64_t n) {
  std::uint64_t total = 0, low = 0, high = 10, digits = 1;
  while (low < n) {
    total += (std::min(n, high) - low) * digits;
    low = high;
    high *= 10;
    ++digits;
  }
  return total;
}

}  // namespace

std::size_t ulog_type_size(ULogType type) {
  switch (type) {
    case ULogType::Int8: case ULogType::UInt8: case ULogType::Bool: case ULogType::Char: return 1;
    case ULogType::Int16: case ULogType::UInt16: return 2;
    case ULogType::Int32: case ULogType::UInt32: case ULogType::Float: return 4;
    case ULogType::Int64: case ULogType::UInt64: case ULogType::Double: return 8;
    case ULogType::Nested: break;
  }
  return 0;
}

std::string_view ulog_type_name(ULogType type) {
  switch (type) {
    case ULogType::Int8: return "int8_t";
    case ULogType::UInt8: return "uint8_t";
    case ULogType::Int16: return "int16_t";
    case ULogType::UInt16: return "uint16_t";
    case ULogType::Int32: return "int32_t";
    case ULogType::UInt32: return "uint32_t";
    case ULogType::Int64: return "int64_t";
    case ULogType::UInt64: return "uint64_t";
    case ULogType::Float: return "float";
    case ULogType::Double: return "double";
    case ULogType::Bool: return "bool";
    case ULogType::Char: return "char";
    case ULogType::Nested: break;
  }
  return "nested";
}

ULogType ulog_type_from_name(std::string_view name) {
  for (int t = 0; t < int(ULogType::Nested); ++t)
    if (ulog_type_name(ULogType(t)) == name) return ULogType(t);
  return ULogType::Nested;
}

std::string_view ulog_level_name(std::uint8_t level) {
  static constexpr std::array<std::string_view, 8> kNames = {"EMERGENCY", "ALERT", "CRITICAL", "ERROR",
                                                              "WARNING", "NOTICE", "INFO", "DEBUG"};
  if (level >= '0' && level <= '7') return kNames[level - '0'];
  return "UNKNOWN";
}

std::optional<double> ULogValue::number() const {
  if (const auto* v = std::get_if<std::int64_t>(&value)) return double(*v);
  if (const auto* v = std::get_if<std::uint64_t>(&value)) return double(*v);
  if (const auto* v = std::get_if<double>(&value)) return *v;
  return std::nullopt;
}

std::string ULogValue::text() const {
  if (const auto* v = std::get_if<std::string>(&value)) return *v;
  if (const auto* v = std::get_if<std::int64_t>(&value)) return integer_text(*v);
  if (const auto* v = std::get_if<std::uint64_t>(&value)) return integer_text(*v);
  if (const auto* v = std::get_if<double>(&value)) return *v != *v ? "nan" : format_number(*v);
  if (const auto spec = parse_type(type)) {
    const ULogType base = ulog_type_from_name(spec->base);
    const std::size_t size = ulog_type_size(base);
    if (size > 0 && bytes.size() == std::size_t(spec->count) * size) {
      std::string text = "[";
      for (std::size_t i = 0; i < spec->count; ++i) {
        if (i > 0) text += ", ";
        const std::string element = value_text(base, reinterpret_cast<const std::byte*>(bytes.data()) + i * size);
        text += element.empty() ? "nan" : element;
      }
      return text + "]";
    }
  }
  return hex_bytes(bytes);
}

// ---------------------------------------------------------------------------------------------
// The parser: one pass over the buffer, message by message.

class ULogParser {
 public:
  ULogParser(std::span<const std::byte> bytes, ULog& log) : bytes_(bytes), log_(log) {}

  void run() {
    read_header();
    std::size_t main_end = bytes_.size();
    std::vector<std::size_t> appended;
    std::size_t position = kHeaderSize;
    // [spec 'B'] The flag bits, when present, are the first message at offset 16.
    if (const auto flags_end = read_flag_bits()) {
      position = *flags_end;
      appended = appended_sections(position);
      if (!appended.empty()) main_end = appended.front();
    }
    read_section(position, main_end);
    // [spec parsers] Appended data continues the data section; each part runs to the next offset.
    for (std::size_t i = 0; i < appended.size(); ++i)
      read_section(appended[i], i + 1 < appended.size() ? appended[i + 1] : bytes_.size());
    finish();
  }

 private:
  // ---- primitive reads (callers have checked the bounds) --------------------------------------
  std::uint64_t u(std::size_t offset, std::size_t n) const { return load_unsigned(bytes_.data() + offset, n); }
  std::string text(std::size_t offset, std::size_t n) const {
    return std::string(reinterpret_cast<const char*>(bytes_.data() + offset), n);
  }

  void warn(std::size_t offset, std::string message) {
    ++log_.warning_count_;
    if (log_.warnings_.size() < ULog::kMaxWarnings) log_.warnings_.push_back({offset, std::move(message)});
  }

  [[noreturn]] void refuse(std::size_t offset, const std::string& message) const {
    throw InputError(log_.source_name_, 0, "", byte_at(offset) + message);
  }

  // ---- header and flag bits -------------------------------------------------------------------
  void read_header() {
    if (bytes_.empty()) refuse(0, "empty file, not a ULog log");
    const std::size_t magic_length = std::min(bytes_.size(), kMagic.size());
    for (std::size_t i = 0; i < magic_length; ++i)
      if (u(i, 1) != kMagic[i]) refuse(i, "not a ULog file (the file does not start with the ULog magic bytes)");
    if (bytes_.size() < kHeaderSize)
      refuse(bytes_.size(), "file cut inside the 16-byte ULog header (" + std::to_string(bytes_.size()) + " bytes)");
    log_.version_ = static_cast<std::uint8_t>(u(7, 1));
    log_.start_timestamp_us_ = u(8, 8);
    // [spec parsers] Versions above 1 are read too; only the known messages are decoded.
    if (log_.version_ > 1)
      warn(7, "ULog format version " + std::to_string(log_.version_) + " is newer than this reader (1); read as 1");
  }

  /// Reads the 'B' message at offset 16, if there is one; returns the offset after it.
  std::optional<std::size_t> read_flag_bits() {
    if (bytes_.size() < kHeaderSize + kMessageHeaderSize || u(kHeaderSize + 2, 1) != 'B') return std::nullopt;
    const std::size_t size = u(kHeaderSize, 2);
    const std::size_t payload = kHeaderSize + kMessageHeaderSize;
    if (payload + size > bytes_.size()) return std::nullopt;  // cut: read_section drops it
    ++log_.message_counts_['B'];
    const std::size_t end = payload + size;
    if (size < 40) {
      // Too short to hold the incompat flags and offsets: incompatible bits cannot be ruled out.
      if (size < 16) {
        warn(kHeaderSize, "flag-bits message of " + std::to_string(size) + " bytes (40 expected) ignored");
        return end;
      }
      warn(kHeaderSize, "flag-bits message of " + std::to_string(size) + " bytes (40 expected): no appended offsets");
    }
    ULogFlagBits flags;
    for (std::size_t i = 0; i < 8; ++i) {
      flags.compat[i] = static_cast<std::uint8_t>(u(payload + i, 1));
      flags.incompat[i] = static_cast<std::uint8_t>(u(payload + 8 + i, 1));
    }
    for (std::size_t i = 0; i < 3 && size >= 40; ++i) flags.appended_offsets[i] = u(payload + 16 + 8 * i, 8);
    // [spec 'B'] Refuse the file if any unknown incompat bit is set.
    for (std::size_t i = 0; i < 8; ++i) {
      const std::uint8_t unknown = flags.incompat[i] & (i == 0 ? ~kIncompatDataAppended : 0xFF);
      if (unknown != 0) {
        char bits[8];
        const auto n = std::to_chars(bits, bits + sizeof bits, unsigned(unknown), 16).ptr - bits;
        refuse(payload + 8 + i, "unknown incompatible flag bits 0x" + std::string(bits, std::size_t(n)) +
                                    " in incompat_flags[" + std::to_string(i) +
                                    "]: this log needs a newer ULog reader");
      }
    }
    log_.flag_bits_ = flags;
    return end;
  }

  /// The usable appended-data offsets: increasing, after the flag bits, inside the file.
  std::vector<std::size_t> appended_sections(std::size_t definitions_start) {
    std::vector<std::size_t> offsets;
    if (!log_.flag_bits_ || !(log_.flag_bits_->incompat[0] & kIncompatDataAppended)) return offsets;
    std::size_t previous = definitions_start;
    for (std::size_t i = 0; i < 3; ++i) {
      const std::uint64_t offset = log_.flag_bits_->appended_offsets[i];
      if (offset == 0) continue;
      if (offset < previous || offset >= bytes_.size()) {
        warn(kHeaderSize + kMessageHeaderSize + 16 + 8 * i,
             "appended_offsets[" + std::to_string(i) + "] = " + std::to_string(offset) +
                 " is outside the file or out of order; ignored");
        continue;
      }
      offsets.push_back(static_cast<std::size_t>(offset));
      previous = static_cast<std::size_t>(offset);
    }
    return offsets;
  }

  // ---- message loop ---------------------------------------------------------------------------
  void read_section(std::size_t position, std::size_t end) {
    while (position < end) {
      if (end - position < kMessageHeaderSize) {
        warn(position, "message header cut at byte " + std::to_string(end) + "; dropped");
        return;
      }
      const std::size_t size = u(position, 2);
      const auto type = static_cast<std::uint8_t>(u(position + 2, 1));
      const bool letter = (type >= 'A' && type <= 'Z') || (type >= 'a' && type <= 'z');
      if (!letter) {
        // Not a message type at all: the framing is lost. [spec 'S'] resynchronise on the
        // next sync message, if the log has any after this point.
        const auto sync = find_sync(position, end);
        if (!sync) {
          warn(position, "corrupt message header (type byte " + std::to_string(type) +
                             "); no sync message follows, the rest of this section (" +
                             std::to_string(end - position) + " bytes) is dropped");
          return;
        }
        warn(position, "corrupt message header (type byte " + std::to_string(type) + "); skipped " +
                           std::to_string(*sync - position) + " bytes to the sync message at byte " +
                           std::to_string(*sync));
        position = *sync;
        continue;
      }
      const std::size_t payload = position + kMessageHeaderSize;
      if (size > end - payload) {
        // [spec parsers] A file (or an appended part) that ends inside a message: drop the message.
        warn(position, std::string("'") + char(type) + "' message of " + std::to_string(size) +
                           " bytes runs past byte " + std::to_string(end) + "; dropped");
        return;
      }
      ++log_.message_counts_[type];
      dispatch(type, position, payload, size);
      position = payload + size;
    }
  }

  /// Offset of the header of the next 'S' message after `position`: its 8 magic bytes start at
  /// position + 4 or later, so the offset returned is always past `position` (the loop advances).
  std::optional<std::size_t> find_sync(std::size_t position, std::size_t end) const {
    const auto* first = reinterpret_cast<const std::uint8_t*>(bytes_.data());
    const std::size_t start = position + kMessageHeaderSize + 1;
    if (start >= end) return std::nullopt;
    const auto* hit = std::search(first + start, first + end, kSyncMagic.begin(), kSyncMagic.end());
    if (hit == first + end) return std::nullopt;
    return std::size_t(hit - first) - kMessageHeaderSize;
  }

  void dispatch(std::uint8_t type, std::size_t at, std::size_t payload, std::size_t size) {
    switch (type) {
      case 'B':
        warn(at, "flag-bits message not at byte 16; ignored");
        break;
      case 'F': read_format(at, payload, size); break;
      case 'I': read_info(at, payload, size, info_kind::info); break;
      case 'P': read_info(at, payload, size, info_kind::parameter); break;
      case 'M': read_multi_info(at, payload, size); break;
      case 'Q': read_default_parameter(at, payload, size); break;
      case 'A': enter_data_section(); read_subscription(at, payload, size); break;
      case 'R': enter_data_section(); read_unsubscription(at, payload, size); break;
      case 'D': enter_data_section(); read_data(at, payload, size); break;
      case 'L': enter_data_section(); read_logging(at, payload, size, false); break;
      case 'C': enter_data_section(); read_logging(at, payload, size, true); break;
      case 'S':
        enter_data_section();
        ++log_.sync_count_;
        if (size < kSyncMagic.size() ||
            !std::equal(kSyncMagic.begin(), kSyncMagic.end(), reinterpret_cast<const std::uint8_t*>(bytes_.data()) + payload))
          warn(at, "sync message without the sync magic bytes");
        break;
      case 'O':
        enter_data_section();
        if (size < 2) {
          warn(at, "dropout message of " + std::to_string(size) + " bytes (2 expected); skipped");
          break;
        }
        log_.dropouts_.push_back({latest_timestamp_, static_cast<std::uint16_t>(u(payload, 2))});
        break;
      default:
        // [spec parsers] Unknown message types are ignored (warned once per type).
        if (!unknown_types_warned_[type]) {
          unknown_types_warned_[type] = true;
          warn(at, std::string("unknown message type '") + char(type) + "' skipped");
        }
        break;
    }
  }

  void enter_data_section() { in_data_section_ = true; }

  // ---- definitions ----------------------------------------------------------------------------
  void read_format(std::size_t at, std::size_t payload, std::size_t size) {
    const std::string definition = text(payload, size);
    const auto colon = definition.find(':');
    if (colon == std::string::npos || colon == 0) {
      warn(at, "format message without 'name:' ignored");
      return;
    }
    ULogFormat format;
    format.name = std::string(trim(std::string_view(definition).substr(0, colon)));
    std::string_view rest = std::string_view(definition).substr(colon + 1);
    while (!rest.empty()) {
      const auto semicolon = rest.find(';');
      const std::string_view item = trim(rest.substr(0, semicolon));
      rest = semicolon == std::string_view::npos ? std::string_view() : rest.substr(semicolon + 1);
      if (item.empty()) continue;
      const auto space = item.find(' ');
      const auto spec = space == std::string_view::npos ? std::nullopt : parse_type(item.substr(0, space));
      const std::string_view name = space == std::string_view::npos ? std::string_view() : trim(item.substr(space + 1));
      if (!spec || name.empty() || name.find(' ') != std::string_view::npos) {
        warn(at, "format '" + format.name + "': malformed field '" + std::string(item) + "'; format ignored");
        return;
      }
      ULogField field;
      field.name = std::string(name);
      field.type_name = std::string(spec->base);
      field.type = ulog_type_from_name(spec->base);
      field.array_size = spec->count;
      field.is_array = spec->is_array;
      format.fields.push_back(std::move(field));
    }
    if (format.name.empty()) {
      warn(at, "format message with an empty name ignored");
      return;
    }
    // Names are unique in a valid log; the first definition wins so that a format never changes
    // under a subscription that already uses it.
    if (log_.formats_.contains(format.name)) {
      warn(at, "format '" + format.name + "' defined again; the first definition is kept");
      return;
    }
    log_.formats_.emplace(format.name, std::move(format));
  }

  enum class info_kind { info, parameter };

  /// "type name" key and the value after it; nullopt (warned) when malformed.
  std::optional<std::pair<std::string, ULogValue>> key_value(std::size_t at, std::size_t key_at,
                                                             std::size_t end, const char* what) {
    if (key_at >= end) {
      warn(at, std::string(what) + " message too short; skipped");
      return std::nullopt;
    }
    const std::size_t key_length = u(key_at, 1);
    if (key_length > end - key_at - 1) {
      warn(at, std::string(what) + " key of " + std::to_string(key_length) + " bytes runs past its message; skipped");
      return std::nullopt;
    }
    const std::string key = text(key_at + 1, key_length);
    const auto space = key.find(' ');
    if (space == std::string::npos || space == 0 || space + 1 == key.size()) {
      warn(at, std::string(what) + " key '" + key + "' is not 'type name'; skipped");
      return std::nullopt;
    }
    const std::size_t value_at = key_at + 1 + key_length;
    return std::make_pair(key.substr(space + 1),
                          decode_value(key.substr(0, space), text(value_at, end - value_at)));
  }

  void read_info(std::size_t at, std::size_t payload, std::size_t size, info_kind kind) {
    auto entry = key_value(at, payload, payload + size, kind == info_kind::info ? "info" : "parameter");
    if (!entry) return;
    if (kind == info_kind::info) {
      log_.info_.insert_or_assign(std::move(entry->first), std::move(entry->second));
      return;
    }
    // [spec 'P'] In the data section a parameter message means the parameter changed.
    if (in_data_section_) {
      log_.parameters_.try_emplace(entry->first, entry->second);
      log_.changed_parameters_.push_back({latest_timestamp_, std::move(entry->first), std::move(entry->second)});
    } else {
      log_.parameters_.insert_or_assign(std::move(entry->first), std::move(entry->second));
    }
  }

  void read_multi_info(std::size_t at, std::size_t payload, std::size_t size) {
    if (size < 2) {
      warn(at, "multi-info message too short; skipped");
      return;
    }
    const bool is_continued = u(payload, 1) != 0;
    auto entry = key_value(at, payload + 1, payload + size, "multi-info");
    if (!entry) return;
    auto& lists = log_.multi_info_[entry->first];
    // [spec 'M'] is_continued=1 continues the previous value of the same key.
    if (!is_continued || lists.empty()) lists.emplace_back();
    lists.back().push_back(std::move(entry->second));
  }

  void read_default_parameter(std::size_t at, std::size_t payload, std::size_t size) {
    if (size < 2) {
      warn(at, "default-parameter message too short; skipped");
      return;
    }
    const auto types = static_cast<std::uint8_t>(u(payload, 1));
    auto entry = key_value(at, payload + 1, payload + size, "default-parameter");
    if (!entry) return;
    log_.default_parameters_.push_back({types, std::move(entry->first), std::move(entry->second)});
  }

  // ---- format resolution ----------------------------------------------------------------------
  struct Layout {
    std::uint32_t size = 0;          // bytes, padding included
    std::uint32_t data_size = 0;     // bytes of non-padding leaves
    std::uint64_t leaves = 0;        // flattened numeric fields
    std::uint64_t name_chars = 0;    // characters of all flattened names
    int height = 1;                  // nesting levels, this one included
  };

  /// Computes the layout of `name` (offsets of its fields included); on failure returns nullopt
  /// and sets `problem`. Successes are memoised; formats are never redefined (first one wins).
  std::optional<Layout> resolve(const std::string& name, int depth, std::string& problem) {
    if (const auto done = layouts_.find(name); done != layouts_.end()) return done->second;
    const auto found = log_.formats_.find(name);
    if (found == log_.formats_.end()) {
      problem = "unknown type '" + name + "'";
      return std::nullopt;
    }
    if (depth > kMaxNestingDepth) {
      problem = "formats nested more than " + std::to_string(kMaxNestingDepth) + " deep";
      return std::nullopt;
    }
    if (!resolving_.insert(name).second) {
      problem = "nesting loop through '" + name + "'";
      return std::nullopt;
    }
    std::optional<Layout> result = layout_of(found->second, depth, problem);
    resolving_.erase(name);
    if (result) layouts_.emplace(name, *result);
    return result;
  }

  std::optional<Layout> layout_of(ULogFormat& format, int depth, std::string& problem) {
    Layout layout;
    std::uint64_t offset = 0;
    for (ULogField& field : format.fields) {
      std::uint64_t element_size = ulog_type_size(field.type);
      Layout child;
      if (field.type == ULogType::Nested) {
        const auto nested = resolve(field.type_name, depth + 1, problem);
        if (!nested) {
          problem = "field '" + field.name + "' of '" + format.name + "': " + problem;
          return std::nullopt;
        }
        child = *nested;
        element_size = child.size;
        // Memoised layouts keep the recursion here shallow, but flattening walks the real depth.
        layout.height = std::max(layout.height, child.height + 1);
        if (layout.height > kMaxNestingDepth) {
          problem = "formats nested more than " + std::to_string(kMaxNestingDepth) + " deep";
          return std::nullopt;
        }
      }
      const std::uint64_t field_size = element_size * field.array_size;  // both <= 65535: no overflow
      if (offset + field_size > kMaxFormatSize) {
        problem = "format '" + format.name + "' is larger than any message can hold (" +
                  std::to_string(kMaxFormatSize) + " bytes)";
        return std::nullopt;
      }
      field.offset = static_cast<std::uint32_t>(offset);
      offset += field_size;
      if (field.is_padding()) continue;
      const std::uint64_t count = field.array_size;
      const bool indexed = field.array_size > 1;  // pyulog names a one-element array like a scalar
      const std::uint64_t name_chars = count * field.name.size() + (indexed ? 2 * count + index_digits(count) : 0);
      if (field.type == ULogType::Nested) {
        layout.data_size += static_cast<std::uint32_t>(count * child.data_size);
        layout.leaves += count * child.leaves;
        // Each leaf of each element carries the prefix "name[i]." before its own name.
        layout.name_chars += child.leaves * (name_chars + count) + count * child.name_chars;
      } else {
        layout.data_size += static_cast<std::uint32_t>(field_size);
        layout.leaves += count;
        layout.name_chars += name_chars;
      }
      if (layout.name_chars > kMaxFlattenedNameChars) {
        problem = "format '" + format.name + "' flattens to more than " +
                  std::to_string(kMaxFlattenedNameChars) + " characters of field names";
        return std::nullopt;
      }
    }
    layout.size = static_cast<std::uint32_t>(offset);
    format.size = layout.size;
    format.problem.clear();
    return layout;
  }

  // ---- data section ---------------------------------------------------------------------------
  void read_subscription(std::size_t at, std::size_t payload, std::size_t size) {
    if (size < 4) {
      warn(at, "subscription message too short; skipped");
      return;
    }
    ULogSubscription subscription;
    subscription.instance = static_cast<std::uint8_t>(u(payload, 1));
    subscription.msg_id = static_cast<std::uint16_t>(u(payload + 1, 2));
    subscription.topic = std::string(trim(text(payload + 3, size - 3)));
    subscription.offset = at;
    ULog::Store store;
    std::string problem;
    if (const auto layout = resolve(subscription.topic, 0, problem)) {
      const ULogFormat& format = log_.formats_.at(subscription.topic);
      subscription.record_size = layout->size;
      subscription.data_size = layout->data_size;
      for (const ULogField& field : format.fields) {
        if (field.name == "timestamp" && field.type == ULogType::UInt64 && !field.is_array) {
          store.has_timestamp = true;
          store.timestamp_offset = field.offset;
        }
      }
      if (!store.has_timestamp) subscription.problem = "format '" + subscription.topic + "' has no uint64_t timestamp field";
      // [spec 'F'] Trailing padding may be left out of the logged data.
      std::uint32_t minimum = layout->size;
      for (auto field = format.fields.rbegin(); field != format.fields.rend() && field->is_padding(); ++field)
        minimum = field->offset;
      subscription.logged_size = minimum;
    } else {
      subscription.problem = problem;
    }
    if (!subscription.problem.empty())
      warn(at, "subscription to '" + subscription.topic + "' (msg_id " + std::to_string(subscription.msg_id) +
                   "): " + subscription.problem + "; its data will be skipped");
    if (subscription.msg_id >= by_msg_id_.size()) by_msg_id_.resize(std::size_t(subscription.msg_id) + 1, -1);
    auto& slot = by_msg_id_[subscription.msg_id];
    if (slot >= 0)
      warn(at, "msg_id " + std::to_string(subscription.msg_id) + " subscribed again; the new subscription replaces it");
    slot = static_cast<int>(log_.subscriptions_.size());
    log_.subscriptions_.push_back(std::move(subscription));
    log_.stores_.push_back(std::move(store));
    overlong_warned_.push_back(false);
  }

  void read_unsubscription(std::size_t at, std::size_t payload, std::size_t size) {
    if (size < 2) {
      warn(at, "unsubscription message too short; skipped");
      return;
    }
    const int index = subscription_index(static_cast<std::uint16_t>(u(payload, 2)));
    if (index >= 0) log_.subscriptions_[std::size_t(index)].removed = true;
  }

  void read_data(std::size_t at, std::size_t payload, std::size_t size) {
    if (size < 2) {
      warn(at, "data message too short; skipped");
      return;
    }
    const auto msg_id = static_cast<std::uint16_t>(u(payload, 2));
    const int index = subscription_index(msg_id);
    if (index < 0) {
      warn(at, "data for msg_id " + std::to_string(msg_id) + ", which has no subscription; skipped");
      return;
    }
    ULogSubscription& subscription = log_.subscriptions_[std::size_t(index)];
    if (!subscription.problem.empty()) return;  // warned once at the subscription
    ULog::Store& store = log_.stores_[std::size_t(index)];
    const std::size_t length = size - 2;
    const std::size_t record = subscription.record_size;
    if (length < subscription.logged_size) {
      warn(at, "data for '" + subscription.topic + "' of " + std::to_string(length) + " bytes, shorter than its format (" +
                   std::to_string(subscription.logged_size) + "); skipped");
      return;
    }
    if (length > record && !overlong_warned_[std::size_t(index)]) {
      overlong_warned_[std::size_t(index)] = true;
      warn(at, "data for '" + subscription.topic + "' of " + std::to_string(length) + " bytes, longer than its format (" +
                   std::to_string(record) + "); the extra bytes are ignored");
    }
    const std::size_t copied = std::min(length, record);
    const auto* data = bytes_.data() + payload + 2;
    store.records.insert(store.records.end(), data, data + copied);
    store.records.resize(store.records.size() + (record - copied), std::byte{0});
    // Read from the stored record, which always has record_size bytes.
    const std::uint64_t timestamp = load_unsigned(store.records.data() + (store.records.size() - record) + store.timestamp_offset, 8);
    store.timestamps.push_back(timestamp);
    store.message_offsets.push_back(at);
    ++subscription.samples;
    latest_timestamp_ = std::max(latest_timestamp_, timestamp);
  }

  void read_logging(std::size_t at, std::size_t payload, std::size_t size, bool tagged) {
    const std::size_t fixed = tagged ? 11 : 9;
    if (size < fixed) {
      warn(at, std::string(tagged ? "tagged " : "") + "logging message too short; skipped");
      return;
    }
    ULogMessage message;
    message.level = static_cast<std::uint8_t>(u(payload, 1));
    if (tagged) message.tag = static_cast<std::uint16_t>(u(payload + 1, 2));
    message.timestamp_us = u(payload + (tagged ? 3 : 1), 8);
    message.text = text(payload + fixed, size - fixed);
    log_.logged_messages_.push_back(std::move(message));
  }

  void finish() {
    log_.last_timestamp_us_ = latest_timestamp_;
    // Resolve every format, so that formats() reports sizes and problems for all of them.
    for (auto& [name, format] : log_.formats_) {
      std::string problem;
      if (!resolve(name, 0, problem)) {
        format.size = 0;
        format.problem = problem;
      }
    }
  }

  std::span<const std::byte> bytes_;
  ULog& log_;
  bool in_data_section_ = false;
  std::uint64_t latest_timestamp_ = 0;
  int subscription_index(std::uint16_t msg_id) const {
    return msg_id < by_msg_id_.size() ? by_msg_id_[msg_id] : -1;
  }

  std::vector<int> by_msg_id_;  // msg_id -> index in subscriptions_, -1 when not subscribed
  std::vector<bool> overlong_warned_;         // parallel to subscriptions
  std::array<bool, 256> unknown_types_warned_{};
  std::unordered_map<std::string, Layout> layouts_;
  std::set<std::string> resolving_;
};

// ---------------------------------------------------------------------------------------------

ULog ULog::parse(std::span<const std::byte> bytes, std::string source_name) {
  ULog log;
  log.source_name_ = std::move(source_name);
  log.file_size_ = bytes.size();
  ULogParser(bytes, log).run();
  return log;
}

ULog ULog::read(const std::string& path) {
  const std::string contents = read_text_file(path);  // binary-safe; InputError naming the file
  return parse(std::as_bytes(std::span(contents.data(), contents.size())), path);
}

ULog read_ulog(const std::string& path) { return ULog::read(path); }

std::size_t ULog::total_samples() const {
  std::size_t total = 0;
  for (const auto& subscription : subscriptions_) total += subscription.samples;
  return total;
}

const ULogSubscription* ULog::subscription(std::string_view topic, unsigned instance) const {
  // The latest subscription wins when a (topic, instance) pair was subscribed more than once.
  for (auto it = subscriptions_.rbegin(); it != subscriptions_.rend(); ++it)
    if (it->topic == topic && it->instance == instance) return &*it;
  return nullptr;
}

const std::vector<std::uint64_t>* ULog::timestamps(std::string_view topic, unsigned instance) const {
  const ULogSubscription* found = subscription(topic, instance);
  if (found == nullptr || !found->problem.empty()) return nullptr;
  return &stores_[std::size_t(found - subscriptions_.data())].timestamps;
}

const std::vector<std::size_t>* ULog::message_offsets(std::string_view topic, unsigned instance) const {
  const ULogSubscription* found = subscription(topic, instance);
  if (found == nullptr || !found->problem.empty()) return nullptr;
  return &stores_[std::size_t(found - subscriptions_.data())].message_offsets;
}

namespace {

void flatten(const std::map<std::string, ULogFormat>& formats, const ULogFormat& format, const std::string& prefix,
             std::uint32_t base, std::vector<ULogFlatField>& out) {
  for (const ULogField& field : format.fields) {
    if (field.is_padding()) continue;
    const ULogFormat* nested = nullptr;
    std::uint32_t element_size = static_cast<std::uint32_t>(ulog_type_size(field.type));
    if (field.type == ULogType::Nested) {
      nested = &formats.at(field.type_name);  // resolved formats only reach here
      element_size = nested->size;
      if (element_size == 0) continue;  // an empty structure has no fields, however many of them
    }
    for (std::uint32_t i = 0; i < field.array_size; ++i) {
      std::string name = prefix + field.name;
      if (field.array_size > 1) {
        name += '[';
        name += std::to_string(i);
        name += ']';
      }
      const std::uint32_t offset = base + field.offset + i * element_size;
      if (nested != nullptr)
        flatten(formats, *nested, name + ".", offset, out);
      else
        out.push_back({std::move(name), field.type, offset});
    }
  }
}

}  // namespace

std::vector<ULogFlatField> ULog::flattened_fields(std::string_view topic, unsigned instance) const {
  std::vector<ULogFlatField> fields;
  const ULogSubscription* found = subscription(topic, instance);
  if (found == nullptr || !found->problem.empty()) return fields;
  const auto format = formats_.find(found->topic);
  if (format == formats_.end() || format->second.size != found->record_size) return fields;
  flatten(formats_, format->second, "", 0, fields);
  return fields;
}

std::vector<std::string> ULog::field_names(std::string_view topic, unsigned instance) const {
  std::vector<std::string> names;
  for (auto& field : flattened_fields(topic, instance)) names.push_back(std::move(field.name));
  return names;
}

std::optional<ULogFlatField> ULog::locate(const ULogSubscription& subscription, std::string_view path) const {
  const auto top = formats_.find(subscription.topic);
  if (top == formats_.end() || top->second.size != subscription.record_size) return std::nullopt;
  const ULogFormat* format = &top->second;
  std::uint32_t offset = 0;
  while (true) {
    const auto dot = path.find('.');
    std::string_view component = path.substr(0, dot);
    std::optional<std::uint32_t> index;
    if (const auto open = component.find('['); open != std::string_view::npos) {
      if (component.back() != ']') return std::nullopt;
      const std::string_view digits = component.substr(open + 1, component.size() - open - 2);
      std::uint32_t value = 0;
      const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
      if (digits.empty() || error != std::errc() || end != digits.data() + digits.size()) return std::nullopt;
      index = value;
      component = component.substr(0, open);
    }
    const auto field = std::find_if(format->fields.begin(), format->fields.end(), [&](const ULogField& f) {
      return f.name == component && !f.is_padding();
    });
    if (field == format->fields.end()) return std::nullopt;
    // "x[i]" for arrays; a one-element array may be named with or without "[0]"; scalars never.
    if (field->array_size > 1 ? !index || *index >= field->array_size : index && (!field->is_array || *index != 0))
      return std::nullopt;
    const ULogFormat* nested = nullptr;
    std::uint32_t element_size = static_cast<std::uint32_t>(ulog_type_size(field->type));
    if (field->type == ULogType::Nested) {
      const auto found = formats_.find(field->type_name);
      if (found == formats_.end()) return std::nullopt;
      nested = &found->second;
      element_size = nested->size;
    }
    offset += field->offset + index.value_or(0) * element_size;
    if (dot == std::string_view::npos) {
      if (nested != nullptr) return std::nullopt;  // a structure, not a number
      if (std::uint64_t(offset) + element_size > subscription.record_size) return std::nullopt;
      return ULogFlatField{std::string(), field->type, offset};
    }
    if (nested == nullptr) return std::nullopt;
    format = nested;
    path = path.substr(dot + 1);
  }
}

std::optional<TimeSeries> ULog::series(std::string_view topic, unsigned instance, std::string_view field) const {
  const ULogSubscription* found = subscription(topic, instance);
  if (found == nullptr || !found->problem.empty()) return std::nullopt;
  const auto location = locate(*found, field);
  if (!location) return std::nullopt;
  const Store& store = stores_[std::size_t(found - subscriptions_.data())];
  TimeSeries series;
  if (found->samples == 0) return series;  // no records: records.data() may be null
  series.timestamps = store.timestamps;
  series.values.resize(found->samples);
  const std::byte* record = store.records.data() + location->offset;
  for (std::size_t i = 0; i < found->samples; ++i, record += found->record_size)
    series.values[i] = load_number(location->type, record);
  return series;
}

void write_ulog_csv(const ULog& log, const ULogSubscription& subscription, std::ostream& out) {
  if (!subscription.problem.empty()) return;
  const std::size_t index = std::size_t(&subscription - log.subscriptions_.data());
  if (index >= log.subscriptions_.size()) return;
  std::vector<ULogFlatField> fields = log.flattened_fields(subscription.topic, subscription.instance);
  if (log.subscription(subscription.topic, subscription.instance) != &subscription) {
    fields.clear();  // an older subscription of the same pair: flatten its own format directly
    const auto format = log.formats_.find(subscription.topic);
    if (format != log.formats_.end() && format->second.size == subscription.record_size)
      flatten(log.formats_, format->second, "", 0, fields);
  }
  std::erase_if(fields, [](const ULogFlatField& f) { return f.name == "timestamp"; });
  std::string line = "timestamp";
  for (const auto& field : fields) line += "," + field.name;
  out << line << '\n';
  const ULog::Store& store = log.stores_[index];
  for (std::size_t i = 0; i < subscription.samples; ++i) {
    const std::byte* record = store.records.data() + i * subscription.record_size;
    line = std::to_string(store.timestamps[i]);
    for (const auto& field : fields) {
      line += ',';
      line += value_text(field.type, record + field.offset);
    }
    out << line << '\n';
  }
}

}  // namespace copterhealth::io
