#include "io/checked_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/diagnostics.h"
#include "io/atomic_file.h"

namespace inkpass::io {

void fail_write(const std::string& final_path, const std::string& message) {
  throw Failure({Severity::error, "write-failed", message, {final_path}, {}},
                ExitCode::frame_failed);
}

CheckedFile::CheckedFile(const std::filesystem::path& path, std::string final_path)
    : path_(path), final_path_(std::move(final_path)) {
  do {
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  } while (fd_ < 0 && errno == EINTR);
  if (fd_ < 0) fail_write(final_path_, std::string("cannot create the file: ") + strerror(errno));
}

CheckedFile::~CheckedFile() {
  if (fd_ >= 0) ::close(fd_);
}

void CheckedFile::record_error(const std::string& what, int error_number) noexcept {
  try {
    if (error_.empty()) error_ = what + ": " + strerror(error_number);
  } catch (...) {  // no memory for the message: still failed
    if (error_.empty()) error_ = "write error";
  }
}

bool CheckedFile::write_at(const void* data, size_t size, uint64_t offset) noexcept {
  std::lock_guard lock(mutex_);
  if (!error_.empty() || fd_ < 0) return false;
  const char* p = static_cast<const char*>(data);
  uint64_t at = offset;
  size_t left = size;
  while (left > 0) {
    const ssize_t n = ::pwrite(fd_, p, left, off_t(at));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      record_error(
          "cannot write " + std::to_string(size) + " bytes at offset " + std::to_string(offset),
          errno);
      return false;
    }
    if (n == 0) {  // pwrite made no progress and gave no reason: treat as a full disk
      record_error("cannot write at offset " + std::to_string(at), ENOSPC);
      return false;
    }
    p += n;
    at += uint64_t(n);
    left -= size_t(n);
  }
  if (at > end_) end_ = at;
  return true;
}

size_t CheckedFile::read_at(void* data, size_t size, uint64_t offset) noexcept {
  std::lock_guard lock(mutex_);
  if (fd_ < 0) return 0;
  char* p = static_cast<char*>(data);
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::pread(fd_, p + done, size - done, off_t(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    done += size_t(n);
  }
  return done;
}

uint64_t CheckedFile::size() const {
  std::lock_guard lock(mutex_);
  return end_;
}

void CheckedFile::finish() {
  std::lock_guard lock(mutex_);
  if (fd_ < 0) fail_write(final_path_, "internal: the file was finished twice");
  // The data reaches the device before the rename makes the name point at it; on NFS and
  // with delayed allocation, write errors surface here or at close.
  if (error_.empty() && ::fsync(fd_) != 0) record_error("cannot flush the file to disk", errno);
  struct stat st {};
  if (error_.empty() && ::fstat(fd_, &st) != 0) record_error("cannot check the file", errno);
  if (error_.empty() && uint64_t(st.st_size) != end_) {
    error_ = "the file on disk is " + std::to_string(st.st_size) + " bytes, " +
             std::to_string(end_) + " were written";
  }
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0 && error_.empty()) record_error("cannot close the file", errno);
  if (!error_.empty()) fail_write(final_path_, error_);
}

void write_file_atomically(const std::string& path, const std::string& bytes) {
  AtomicOutput output(path);
  CheckedFile file(output.temp_path(), path);
  file.write_at(bytes.data(), bytes.size(), 0);
  file.finish();
  output.commit();
}

}  // namespace inkpass::io
