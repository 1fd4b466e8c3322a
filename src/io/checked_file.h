#pragma once
// A file written with every result checked, for the writers under AtomicOutput: each write
// (short writes and EINTR retried), the flush to the device (fsync) and the close, then the
// size on disk against the bytes written. A full disk, a quota, a file-size limit or an I/O
// error becomes a Failure naming the file, never a short file that looks complete
// (issue 18: OIIO's PNG writer reported success on a full disk).
//
// Writes never fail towards the encoder: after the first error they are dropped and the
// error is kept for finish(). Encoders then run to their end without seeing a short write,
// so libjpeg's default error handler (exit(1)) and OpenEXR's destructor, which swallows the
// error of its last write (the line-offset table), cannot lose it.

#include <cstdint>
#include <filesystem>
#include <mutex>
#include <string>

namespace inkpass::io {

// Throws Failure (write-failed, frame_failed) naming the file the user asked for.
[[noreturn]] void fail_write(const std::string& final_path, const std::string& message);

class CheckedFile {
 public:
  // Creates `path`, which must not exist (O_EXCL). Messages name `final_path`: the file the
  // user asked for, not the temporary. Throws Failure (frame_failed) when it cannot.
  CheckedFile(const std::filesystem::path& path, std::string final_path);
  ~CheckedFile();  // closes an unfinished file without checks (its caller is failing)
  CheckedFile(const CheckedFile&) = delete;
  CheckedFile& operator=(const CheckedFile&) = delete;

  const std::filesystem::path& path() const { return path_; }

  // Writes `size` bytes at `offset`; thread-safe. Returns false once any write has failed.
  bool write_at(const void* data, size_t size, uint64_t offset) noexcept;
  // Reads back what was written (libtiff rereads its directory); returns the bytes read.
  size_t read_at(void* data, size_t size, uint64_t offset) noexcept;
  // One past the last byte written: the size the file must have.
  uint64_t size() const;

  // fsync, close and the size check; throws Failure (write-failed, frame_failed) with the
  // first error of any step. Call once, after the encoder has finished.
  void finish();

 private:
  void record_error(const std::string& what, int error_number) noexcept;

  int fd_ = -1;
  std::filesystem::path path_;
  std::string final_path_;
  mutable std::mutex mutex_;
  uint64_t end_ = 0;
  std::string error_;  // empty: no error so far
};

// Writes `bytes` to `path` through AtomicOutput and CheckedFile: the old file stays whole
// until the new one is complete on disk. Throws Failure (frame_failed) naming `path`.
void write_file_atomically(const std::string& path, const std::string& bytes);

}  // namespace inkpass::io
