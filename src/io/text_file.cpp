#include "copterhealth/io/text_file.hpp"

#include <atomic>
#include <charconv>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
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

/// The top-most of `path` and its ancestors that does not exist; empty when `path` exists.
std::filesystem::path top_missing_ancestor(const std::filesystem::path& path) {
  std::error_code error;
  std::filesystem::path top;
  for (std::filesystem::path p = std::filesystem::absolute(path, error);
       !p.empty() && !std::filesystem::exists(p, error); p = p.parent_path()) {
    top = p;
    if (p == p.parent_path()) break;
  }
  return top;
}

constexpr int kLockHeld = -1;      // another process holds the lock
constexpr int kLockFailed = -2;    // the lock file cannot be made (errno says why)

/// Takes the lock file `lock` (flock, exclusive): its descriptor, kLockHeld or kLockFailed.
/// The holder removes the file when it lets go, so a lock taken on a file no longer under that
/// name is let go and the name tried again.
int take_lock(const std::filesystem::path& lock) {
  for (int attempt = 0; attempt < 16; ++attempt) {
    const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) return kLockFailed;
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd);
      return kLockHeld;
    }
    struct stat held {}, named {};
    if (::fstat(fd, &held) == 0 && ::stat(lock.c_str(), &named) == 0 && held.st_dev == named.st_dev &&
        held.st_ino == named.st_ino) {
      // The process id, for the message of a run that finds the lock taken (best effort).
      const std::string pid = std::to_string(::getpid()) + "\n";
      if (::ftruncate(fd, 0) == 0) [[maybe_unused]] const auto written = ::write(fd, pid.data(), pid.size());
      return fd;
    }
    ::close(fd);
  }
  return kLockHeld;
}

}  // namespace

CreatedDirectoryGuard::CreatedDirectoryGuard(const std::filesystem::path& directory) {
  if (directory.empty()) throw InputError("", 0, "--out", "an empty output directory");
  const std::filesystem::path top = top_missing_ancestor(directory);
  std::error_code error;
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
  created_parent_ = top_missing_ancestor(parent);
  std::error_code made;
  std::filesystem::create_directories(parent, made);
  auto refuse = [&](const std::string& reason) {
    if (!created_parent_.empty()) std::filesystem::remove_all(created_parent_, error);
    throw InputError(final_.string(), 0, "--out", reason);
  };
  if (made) refuse("cannot create output directory: " + made.message());
  lock_ = final_;
  lock_ += ".lock";
  lock_fd_ = take_lock(lock_);
  if (lock_fd_ == kLockFailed) refuse("cannot create its lock file " + lock_.string() + ": " + std::strerror(errno));
  if (lock_fd_ == kLockHeld) {
    std::string holder;
    std::getline(std::ifstream(lock_), holder);
    refuse("is being written by another run" + (holder.empty() ? std::string() : " (process " + holder + ")") +
           "; wait for it to end or choose another --out");
  }
  temporary_ = sibling(final_, "tmp");
  std::filesystem::create_directory(temporary_, made);
  if (made || !std::filesystem::is_directory(temporary_, error)) {
    release_lock();
    refuse("cannot create output directory: " + made.message());
  }
}

OutputDirectory::~OutputDirectory() {
  if (!committed_) {
    std::error_code ignored;
    std::filesystem::remove_all(temporary_, ignored);
    release_lock();
    if (!created_parent_.empty()) std::filesystem::remove_all(created_parent_, ignored);
  }
}

void OutputDirectory::release_lock() {
  if (lock_fd_ < 0) return;
  ::unlink(lock_.c_str());  // before letting go: a run that then takes the lock made its own file
  ::close(lock_fd_);
  lock_fd_ = -1;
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
  release_lock();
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
