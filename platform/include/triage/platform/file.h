// Files: whole-file reads, a pread-backed ByteSource for streaming packs, and atomic
// writes (temporary file in the same directory, fsync, rename, fsync of the directory) so
// a crash or a full disk never leaves a half-written file at the destination.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "triage/byte_source.h"
#include "triage/error.h"

namespace triage::platform {

// FileNotFound, FileReadFailed.
Error read_file(const std::string& path, std::vector<uint8_t>& out);

// Writes `bytes` to `path` atomically. On any failure the destination is untouched and the
// temporary file removed. FileWriteFailed; `detail` (optional) gets strerror text.
Error write_file_atomic(const std::string& path, const void* data, size_t bytes,
                        std::string* detail = nullptr);

// (A build with the tests, TRIAGE_TEST_HOOKS, simulates a full disk: with
// TRIAGE_FAIL_WRITE_AFTER=N in the environment, writes fail with ENOSPC once N bytes have been
// written in the process.)

class FileSource final : public ByteSource {
 public:
  FileSource() = default;
  ~FileSource() override;
  FileSource(const FileSource&) = delete;
  FileSource& operator=(const FileSource&) = delete;

  Error open(const std::string& path);
  void close();
  uint64_t size() const override { return size_; }
  Error read(uint64_t offset, void* dst, size_t bytes) override;

 private:
  int fd_ = -1;
  uint64_t size_ = 0;
};

bool file_exists(const std::string& path);
// Creates the directory and its parents; FileWriteFailed when it cannot.
Error make_directories(const std::string& path);
// Installs handlers for SIGINT, SIGTERM and SIGHUP that delete the temporary a
// write_file_atomic is writing at that moment, then die of the signal as before: an
// interrupted tool leaves neither a partial output nor a stray temporary. (SIGKILL cannot be
// caught: the output path is still never partial, but a `<path>.tmp.<pid>` may stay.)
void remove_temporaries_on_signal();

}  // namespace triage::platform
