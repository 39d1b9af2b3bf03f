// Whole-file reading with clear errors, and output that never looks complete when it is not.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>

namespace copterhealth::io {

/// The contents of a file; InputError naming it when it cannot be read.
std::string read_text_file(const std::string& path);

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
  /// Flush, check for write errors, rename. Throws std::runtime_error on failure.
  void commit();

 private:
  std::filesystem::path path_;
  std::filesystem::path temporary_;
  std::ofstream stream_;
  bool committed_ = false;
};

/// Creates a directory (and its missing parents) for a command's outputs. Unless keep() is
/// called, the destructor removes what it created, with anything written into it, so a refused
/// or failed run leaves no output directory behind. A directory that existed is left alone.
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

/// Shortest text that reads back as exactly `value` ("nan" never appears: callers print
/// missing values as empty cells).
std::string format_number(double value);

}  // namespace copterhealth::io
