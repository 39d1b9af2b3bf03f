// Whole-file reading with clear errors, and output that never looks complete when it is not.
#pragma once

#include <array>
#include <charconv>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <string>
#include <string_view>

namespace copterhealth::io {

/// The most a file of settings (a scenario, a model, a mixture, labels) may hold, and the most
/// any input file read whole (a log) may hold: a larger one, or an endless one (/dev/zero), is
/// refused with the limit named.
inline constexpr std::size_t kSettingsFileLimit = std::size_t{16} << 20;  // 16 MiB
inline constexpr std::size_t kInputFileLimit = std::size_t{4} << 30;      // 4 GiB

/// The contents of a file; InputError naming it when it cannot be read or holds more than
/// `limit` bytes.
std::string read_text_file(const std::string& path, std::size_t limit = kInputFileLimit);

/// An output file written under a temporary name in the same directory and renamed onto its
/// final name by commit(). If commit() is never called (a refusal, an exception), the temporary
/// file is removed and nothing with the final name appears.
class AtomicOutputFile {
 public:
  explicit AtomicOutputFile(std::filesystem::path path);
  ~AtomicOutputFile();
  AtomicOutputFile(const AtomicOutputFile&) = delete;
  AtomicOutputFile& operator=(const AtomicOutputFile&) = delete;

  std::ofstream& stream() { return stream_; }
  /// InputError naming the output file once a write has failed (a full disk): the long writers
  /// call it as they go, so that the failure stops the run when it happens, not at the end.
  void check() const;
  /// Flush, check for write errors (as check()), rename.
  void commit();

 private:
  std::filesystem::path path_;
  std::filesystem::path temporary_;
  std::ofstream stream_;
  bool committed_ = false;
};

/// Creates a directory (and its missing parents) for an output file. Unless keep() is called,
/// the destructor removes what it created, with anything written into it. A directory that
/// existed is left alone.
class CreatedDirectoryGuard {
 public:
  explicit CreatedDirectoryGuard(const std::filesystem::path& directory);
  ~CreatedDirectoryGuard();
  CreatedDirectoryGuard(const CreatedDirectoryGuard&) = delete;
  CreatedDirectoryGuard& operator=(const CreatedDirectoryGuard&) = delete;
  void keep() { created_.clear(); }

 private:
  std::filesystem::path created_;  // the top-most directory this guard created; empty if none
};

/// A command's output directory, claimed whole. Everything is written into a fresh temporary
/// directory beside it (path(): DIR.tmp-PID-N), and commit() puts that in place of DIR by
/// renaming; a DIR that existed is replaced whole, and removed only once the new one is in
/// place. Unless commit() is called, the destructor removes the temporary directory (and any
/// parent it made), so a refused, failed or interrupted run leaves DIR as it was. DIR is locked
/// for the object's lifetime (flock on DIR.lock beside it, removed when let go): a second run
/// on one DIR is refused (InputError) while the first is running.
class OutputDirectory {
 public:
  /// InputError naming the path when it is empty, `.` or `..`, an existing non-directory, or
  /// cannot be made.
  explicit OutputDirectory(const std::filesystem::path& directory);
  ~OutputDirectory();
  OutputDirectory(const OutputDirectory&) = delete;
  OutputDirectory& operator=(const OutputDirectory&) = delete;

  /// Where the outputs are written until commit().
  const std::filesystem::path& path() const { return temporary_; }
  void commit();

 private:
  std::filesystem::path final_, temporary_;
  std::filesystem::path created_parent_;  // the top-most missing parent this object made
  std::filesystem::path lock_;            // DIR.lock
  int lock_fd_ = -1;                      // held while >= 0
  bool committed_ = false;

  void release_lock();
};

/// Shortest text that reads back as exactly `value` ("nan" never appears: callers print
/// missing values as empty cells).
std::string format_number(double value);

/// One line of a CSV file, assembled in a fixed buffer and handed to the stream in one write
/// when it ends (or when the buffer fills): doubles as format_number writes them, integers and
/// text as `std::ostream <<` does. Byte for byte what `out << format_number(x)` cell by cell
/// gives, without a std::string and a stream sentry per cell: the flight CSVs write some 40
/// numbers per step, and this halves what writing them costs (docs/performance.md).
class CsvLine {
 public:
  explicit CsvLine(std::ostream& out) : out_(out) {}
  ~CsvLine() { flush(); }
  CsvLine(const CsvLine&) = delete;
  CsvLine& operator=(const CsvLine&) = delete;

  CsvLine& operator<<(char c) {
    make_room(1);
    buffer_[size_++] = c;
    return *this;
  }
  CsvLine& operator<<(std::string_view text);
  CsvLine& operator<<(double value) { return append_chars(value); }
  template <std::integral T>
    requires(!std::same_as<T, char> && !std::same_as<T, bool>)
  CsvLine& operator<<(T value) {
    return append_chars(value);
  }
  /// The value, or nothing (an empty cell) for NaN: no reading, no value yet.
  CsvLine& value_or_empty(double value) { return std::isnan(value) ? *this : *this << value; }
  /// Hands what is buffered to the stream (the destructor does it too).
  void flush();

 private:
  static constexpr std::size_t kCapacity = 4096;
  static constexpr std::size_t kLongestNumber = 32;  // -d.dddddddddddddddde-308: 24 characters

  void make_room(std::size_t size) {
    if (kCapacity - size_ < size) flush();
  }
  template <class T>
  CsvLine& append_chars(T value) {
    make_room(kLongestNumber);
    size_ = static_cast<std::size_t>(std::to_chars(buffer_.data() + size_, buffer_.data() + kCapacity, value).ptr -
                                     buffer_.data());
    return *this;
  }

  std::ostream& out_;
  std::array<char, kCapacity> buffer_;
  std::size_t size_ = 0;
};

}  // namespace copterhealth::io
