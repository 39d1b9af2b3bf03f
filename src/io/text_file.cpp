#include "copterhealth/io/text_file.hpp"

#include <atomic>
#include <charconv>
#include <cerrno>
#include <cstring>
#include <random>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <unistd.h>

#include "copterhealth/core/error.hpp"

namespace copterhealth::io {

std::string read_text_file(const std::string& path, std::size_t limit) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error))
    throw InputError(path, 0, "", "is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "cannot open file for reading");
  std::string text;
  constexpr std::size_t kChunk = std::size_t{1} << 20;
  while (in) {
    const std::size_t size = text.size();
    text.resize(size + kChunk);
    in.read(text.data() + size, static_cast<std::streamsize>(kChunk));
    text.resize(size + static_cast<std::size_t>(in.gcount()));
    if (text.size() > limit)
      throw InputError(path, 0, "", "holds more than " + std::to_string(limit >> 20) + " MiB, the limit for this input");
  }
  if (in.bad()) throw InputError(path, 0, "", "read error");
  return text;
}

AtomicOutputFile::AtomicOutputFile(std::filesystem::path path) : path_(std::move(path)) {
  if (path_.empty()) throw InputError("", 0, "--out", "an empty output path");
  std::error_code error;
  if (std::filesystem::is_directory(path_, error))
    throw InputError(path_.string(), 0, "", "is a directory; expected the name of an output file");
  // Unique per process and object, so parallel writers to one directory do not collide.
  temporary_ = path_;
  temporary_ += ".tmp-" + std::to_string(::getpid()) + "-" +
                std::to_string(reinterpret_cast<std::uintptr_t>(this) & 0xffffff);
  stream_.open(temporary_, std::ios::binary | std::ios::trunc);
  if (!stream_) throw InputError(path_.string(), 0, "", "cannot open output file for writing");
}

AtomicOutputFile::~AtomicOutputFile() {
  if (!committed_) {
    stream_.close();
    std::error_code ignored;
    std::filesystem::remove(temporary_, ignored);
  }
}

void AtomicOutputFile::check() const {
  // A full disk, a quota: the output's place cannot take it, as with an output path that
  // cannot be made (exit 2, naming the file the user asked for).
  if (!stream_) throw InputError(path_.string(), 0, "", std::string("cannot write the output: ") + std::strerror(errno));
}

void AtomicOutputFile::commit() {
  stream_.flush();
  check();
  stream_.close();
  std::filesystem::rename(temporary_, path_);
  committed_ = true;
}

namespace {

/// A name beside `path` no other object of any process uses: PATH.KIND-PID-N.
std::filesystem::path sibling(const std::filesystem::path& path, const char* kind) {
  static std::atomic<unsigned> counter{0};
  std::filesystem::path name = path;
  name += std::string(".") + kind + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  return name;
}

}  // namespace

CreatedDirectoryGuard::CreatedDirectoryGuard(const std::filesystem::path& directory) {
  if (directory.empty()) throw InputError("", 0, "--out", "an empty output directory");
  std::error_code error;
  std::filesystem::path top;
  for (std::filesystem::path p = std::filesystem::absolute(directory, error);
       !p.empty() && !std::filesystem::exists(p, error); p = p.parent_path()) {
    top = p;
    if (p == p.parent_path()) break;
  }
  std::filesystem::create_directories(directory, error);
  if (error || !std::filesystem::is_directory(directory))
    throw InputError(directory.string(), 0, "", "cannot create output directory: " + error.message());
  created_ = top;
}

CreatedDirectoryGuard::~CreatedDirectoryGuard() {
  if (created_.empty()) return;
  std::error_code ignored;
  std::filesystem::remove_all(created_, ignored);
}

OutputDirectory::OutputDirectory(const std::filesystem::path& directory) {
  final_ = directory.lexically_normal();
  if (final_.has_filename() == false && final_.has_parent_path()) final_ = final_.parent_path();  // "d/" is d
  if (directory.empty()) throw InputError("", 0, "--out", "an empty output directory");
  if (final_.filename() == "." || final_.filename() == "..")
    throw InputError(directory.string(), 0, "--out", "name the output directory itself, not '.' or '..'");
  std::error_code error;
  if (std::filesystem::exists(final_, error) && !std::filesystem::is_directory(final_, error))
    throw InputError(final_.string(), 0, "--out", "exists and is not a directory");
  const std::filesystem::path parent = final_.has_parent_path() ? final_.parent_path() : ".";
  for (std::filesystem::path p = std::filesystem::absolute(parent, error);
       !p.empty() && !std::filesystem::exists(p, error); p = p.parent_path()) {
    created_parent_ = p;
    if (p == p.parent_path()) break;
  }
  std::error_code made;
  std::filesystem::create_directories(parent, made);
  temporary_ = sibling(final_, "tmp");
  if (!made) std::filesystem::create_directory(temporary_, made);
  if (made || !std::filesystem::is_directory(temporary_, error)) {
    if (!created_parent_.empty()) std::filesystem::remove_all(created_parent_, error);
    throw InputError(final_.string(), 0, "--out", "cannot create output directory: " + made.message());
  }
}

OutputDirectory::~OutputDirectory() {
  if (committed_) return;
  std::error_code ignored;
  std::filesystem::remove_all(temporary_, ignored);
  if (!created_parent_.empty()) std::filesystem::remove_all(created_parent_, ignored);
}

void OutputDirectory::commit() {
  std::error_code error;
  if (std::filesystem::exists(final_, error)) {
    const std::filesystem::path previous = sibling(final_, "old");
    std::filesystem::rename(final_, previous);  // throws filesystem_error naming both
    std::filesystem::rename(temporary_, final_);
    std::filesystem::remove_all(previous, error);
  } else {
    std::filesystem::rename(temporary_, final_);
  }
  committed_ = true;
}

CsvLine& CsvLine::operator<<(std::string_view text) {
  make_room(text.size());
  if (text.size() > kCapacity) {
    out_.write(text.data(), static_cast<std::streamsize>(text.size()));
    return *this;
  }
  text.copy(buffer_.data() + size_, text.size());
  size_ += text.size();
  return *this;
}

void CsvLine::flush() {
  out_.write(buffer_.data(), static_cast<std::streamsize>(size_));
  size_ = 0;
}

std::string format_number(double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

}  // namespace copterhealth::io
