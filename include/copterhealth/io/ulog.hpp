// PX4 ULog reader, written against the published format: the PX4 User Guide page "ULog File
// Format" (https://docs.px4.io/main/en/dev_log/ulog_file_format.html), cited as [spec];
// decisions and limits in docs/ulog.md.
//
// Reading is permissive where the format lets a reader recover and strict where it does not:
// - refused with InputError ("byte N: ..."): an empty file, a header cut short, bad magic, and
//   incompatible flag bits this reader does not know;
// - recorded as a warning and read on: a message cut at the end of the file or of an appended
//   section (dropped), unknown message types (skipped), formats that cannot be decoded (unknown
//   nested type, a nesting loop, a size no message could hold), subscriptions to such formats,
//   data for unknown message ids, and corrupt framing (resynchronised on the next sync message
//   when there is one, else the rest of that section is dropped).
// Every read is bounds-checked against the buffer; no length field from the file sizes an
// allocation beyond what the file itself holds.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace copterhealth::io {

/// The basic types of ULog fields ([spec] "Data Types"), plus Nested for a field whose type is
/// another format.
enum class ULogType : std::uint8_t {
  Int8, UInt8, Int16, UInt16, Int32, UInt32, Int64, UInt64, Float, Double, Bool, Char, Nested
};

/// Size in bytes of a basic type; 0 for Nested.
std::size_t ulog_type_size(ULogType type);
/// The type as written in formats ("int8_t", "float", ...); "nested" for Nested.
std::string_view ulog_type_name(ULogType type);
/// The basic type called `name`, or Nested when it is not a basic type name.
ULogType ulog_type_from_name(std::string_view name);

/// One field of an 'F' message, e.g. `float[3] accelerometer_m_s2`.
struct ULogField {
  std::string name;
  std::string type_name;           // "float", "uint8_t", or the name of a nested format
  ULogType type = ULogType::Nested;
  std::uint32_t array_size = 1;    // number of elements; 1 for a scalar
  bool is_array = false;           // written with [N]
  std::uint32_t offset = 0;        // byte offset inside the format, once the format resolves

  /// Fields named `_padding...` only align the next field: they are never data.
  bool is_padding() const { return name.starts_with("_padding"); }
};

/// An 'F' message: a named, packed (unaligned) layout of fields.
struct ULogFormat {
  std::string name;
  std::vector<ULogField> fields;
  std::uint32_t size = 0;   // bytes including padding; 0 when it does not resolve
  std::string problem;      // why it cannot be decoded (unknown type, loop, too large); empty if fine
};

/// The value of an 'I', 'M', 'P' or 'Q' message, decoded by the type written in its key.
struct ULogValue {
  std::string type;  // as written in the key: "int32_t", "float", "char[12]", "uint8_t[16]"
  /// char[N]: the text (no NUL is added or removed); signed integers; unsigned integers and
  /// bool; float and double (a float is widened exactly); monostate for arrays of numbers,
  /// nested types and values whose size does not match their type (see `bytes`).
  std::variant<std::monostate, std::int64_t, std::uint64_t, double, std::string> value;
  std::string bytes;  // the value's bytes as stored

  /// The scalar as a double (integers above 2^53 round), nullopt for text and arrays.
  std::optional<double> number() const;
  /// Text as is; integers in full; floating point as the shortest text that reads back exactly;
  /// arrays of numbers as "[a, b, ...]"; anything else as hex bytes.
  std::string text() const;
};

/// A 'P' message in the data section: the parameter changed in flight. The message itself has
/// no timestamp: this is the largest data timestamp read before it in the file.
struct ULogParameterChange {
  std::uint64_t timestamp_us = 0;
  std::string name;
  ULogValue value;
};

/// A 'Q' message. Bit 0 of `default_types`: system-wide default; bit 1: current configuration.
struct ULogDefaultParameter {
  std::uint8_t default_types = 0;
  std::string name;
  ULogValue value;
};

/// An 'L' or a tagged 'C' message: a line of the autopilot's console log.
struct ULogMessage {
  std::uint64_t timestamp_us = 0;
  std::uint8_t level = 0;                // as stored: ASCII '0' (EMERG) .. '7' (DEBUG)
  std::string text;
  std::optional<std::uint16_t> tag;      // 'C' messages only
};
/// "EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING", "NOTICE", "INFO", "DEBUG" for the ASCII
/// digits '0'..'7' (pyulog's names); "UNKNOWN" otherwise.
std::string_view ulog_level_name(std::uint8_t level);

/// An 'O' message: the logger lost `duration_ms` of data. Timestamped like ULogParameterChange.
struct ULogDropout {
  std::uint64_t timestamp_us = 0;
  std::uint16_t duration_ms = 0;
};

/// An 'A' message and what was read for it.
struct ULogSubscription {
  std::string topic;            // the format's name
  std::uint8_t instance = 0;    // multi_id: 0 for the first instance, 1, 2, ... for more sensors
  std::uint16_t msg_id = 0;
  std::size_t samples = 0;      // 'D' messages stored
  std::uint32_t record_size = 0;  // bytes per sample as the format defines them (padding included)
  std::uint32_t data_size = 0;    // bytes of non-padding fields (pyulog's "message size")
  std::uint32_t logged_size = 0;  // bytes a 'D' message must carry: record_size less trailing padding
  std::size_t offset = 0;       // byte offset of the 'A' message in the file
  bool removed = false;         // an 'R' message unsubscribed it
  std::string problem;          // why its samples cannot be decoded; empty when they can
};

/// The 'B' message, when there is one.
struct ULogFlagBits {
  std::array<std::uint8_t, 8> compat{};
  std::array<std::uint8_t, 8> incompat{};
  std::array<std::uint64_t, 3> appended_offsets{};
};

/// Something the reader skipped or repaired, at a byte offset of the file.
struct ULogWarning {
  std::size_t offset = 0;
  std::string message;
};

/// One numeric field of one subscription over time.
struct TimeSeries {
  std::vector<std::uint64_t> timestamps;  // µs since boot, as logged
  std::vector<double> values;             // same length as timestamps
};

/// A flattened numeric field: its pyulog-style name ("accelerometer_m_s2[0]", "esc[2].esc_rpm"),
/// type and byte offset inside a sample.
struct ULogFlatField {
  std::string name;
  ULogType type = ULogType::Nested;
  std::uint32_t offset = 0;
};

class ULog {
 public:
  /// Reads and parses a file; InputError naming it when it cannot be read or is refused.
  static ULog read(const std::string& path);
  /// Parses a ULog held in memory; `source_name` names it in errors. No I/O.
  static ULog parse(std::span<const std::byte> bytes, std::string source_name);

  const std::string& source_name() const { return source_name_; }
  std::size_t file_size() const { return file_size_; }

  // Header and flag bits.
  std::uint8_t version() const { return version_; }
  std::uint64_t start_timestamp_us() const { return start_timestamp_us_; }
  /// The largest data timestamp read (0 when there is none).
  std::uint64_t last_timestamp_us() const { return last_timestamp_us_; }
  const std::optional<ULogFlagBits>& flag_bits() const { return flag_bits_; }

  // Definitions.
  const std::map<std::string, ULogFormat>& formats() const { return formats_; }
  const std::map<std::string, ULogValue>& info() const { return info_; }
  /// 'M' messages by key: each list starts with an is_continued=0 message and gathers the
  /// continuations that follow it.
  const std::map<std::string, std::vector<std::vector<ULogValue>>>& multi_info() const { return multi_info_; }
  /// Parameters as set when logging started ('P' in the definitions section, or the first
  /// value seen of a parameter that only appears later).
  const std::map<std::string, ULogValue>& parameters() const { return parameters_; }
  const std::vector<ULogParameterChange>& changed_parameters() const { return changed_parameters_; }
  const std::vector<ULogDefaultParameter>& default_parameters() const { return default_parameters_; }

  // Data section.
  const std::vector<ULogMessage>& logged_messages() const { return logged_messages_; }
  const std::vector<ULogDropout>& dropouts() const { return dropouts_; }
  const std::vector<ULogSubscription>& subscriptions() const { return subscriptions_; }
  std::size_t sync_count() const { return sync_count_; }
  /// Complete messages read, by message type byte ('A', 'D', ...), unknown types included.
  const std::map<std::uint8_t, std::size_t>& message_counts() const { return message_counts_; }
  /// Data samples stored over all subscriptions.
  std::size_t total_samples() const;
  /// Up to kMaxWarnings warnings, in file order; warning_count() counts them all.
  const std::vector<ULogWarning>& warnings() const { return warnings_; }
  std::size_t warning_count() const { return warning_count_; }
  static constexpr std::size_t kMaxWarnings = 100;

  /// The subscription of `topic` with multi_id `instance`, or nullptr.
  const ULogSubscription* subscription(std::string_view topic, unsigned instance = 0) const;
  /// Every numeric field of the topic, flattened in format order (padding left out, the
  /// timestamp included), or empty when there is no such decodable subscription.
  std::vector<ULogFlatField> flattened_fields(std::string_view topic, unsigned instance = 0) const;
  std::vector<std::string> field_names(std::string_view topic, unsigned instance = 0) const;
  /// The samples of one numeric field: "x", "x[3]", "a.b", "a[1].b[2]" (an array of one element
  /// is named like a scalar, as pyulog does; "x[0]" is accepted for it too). nullopt when the
  /// topic, instance or field does not exist, the field is not numeric, or the subscription's
  /// data cannot be decoded.
  std::optional<TimeSeries> series(std::string_view topic, unsigned instance, std::string_view field) const;
  /// The timestamps of one subscription's samples, in file order.
  const std::vector<std::uint64_t>* timestamps(std::string_view topic, unsigned instance = 0) const;
  /// The byte offset in the file of the 'D' message of each stored sample, parallel to
  /// timestamps(): what an editor of the file (io/ulog_injection.hpp) needs.
  const std::vector<std::size_t>* message_offsets(std::string_view topic, unsigned instance = 0) const;

 private:
  friend class ULogParser;
  friend void write_ulog_csv(const ULog& log, const ULogSubscription& subscription, std::ostream& out);

  struct Store {                          // the samples of one subscription
    std::vector<std::byte> records;       // samples * record_size bytes
    std::vector<std::uint64_t> timestamps;
    std::vector<std::size_t> message_offsets;
    std::uint32_t timestamp_offset = 0;
    bool has_timestamp = false;
  };
  std::optional<ULogFlatField> locate(const ULogSubscription& subscription, std::string_view field) const;

  std::string source_name_;
  std::size_t file_size_ = 0;
  std::uint8_t version_ = 0;
  std::uint64_t start_timestamp_us_ = 0;
  std::uint64_t last_timestamp_us_ = 0;
  std::optional<ULogFlagBits> flag_bits_;
  std::map<std::string, ULogFormat> formats_;
  std::map<std::string, ULogValue> info_;
  std::map<std::string, std::vector<std::vector<ULogValue>>> multi_info_;
  std::map<std::string, ULogValue> parameters_;
  std::vector<ULogParameterChange> changed_parameters_;
  std::vector<ULogDefaultParameter> default_parameters_;
  std::vector<ULogMessage> logged_messages_;
  std::vector<ULogDropout> dropouts_;
  std::vector<ULogSubscription> subscriptions_;
  std::vector<Store> stores_;             // parallel to subscriptions_
  std::size_t sync_count_ = 0;
  std::map<std::uint8_t, std::size_t> message_counts_;
  std::vector<ULogWarning> warnings_;
  std::size_t warning_count_ = 0;
};

/// ULog::read(path).
ULog read_ulog(const std::string& path);

/// Writes one subscription as CSV: a header `timestamp,<flattened fields...>` then one row per
/// sample. Integers are written in full, floating point as the shortest text that reads back as
/// the same double; NaN is an empty cell. Nothing is written for an undecodable subscription.
void write_ulog_csv(const ULog& log, const ULogSubscription& subscription, std::ostream& out);

}  // namespace copterhealth::io
