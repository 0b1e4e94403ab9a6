// Where pack bytes come from. The engine core makes no OS calls: the platform layer
// supplies a file-backed source (platform/file.h), tests an in-memory one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "triage/error.h"

namespace triage {

class ByteSource {
 public:
  virtual ~ByteSource() = default;
  virtual uint64_t size() const = 0;
  // Reads exactly `bytes` at `offset`; FileReadFailed (never a short read) otherwise.
  virtual Error read(uint64_t offset, void* dst, size_t bytes) = 0;
};

class MemorySource final : public ByteSource {
 public:
  MemorySource(const void* data, size_t size) : data_(static_cast<const uint8_t*>(data)), size_(size) {}
  uint64_t size() const override { return size_; }
  Error read(uint64_t offset, void* dst, size_t bytes) override {
    if (offset > size_ || bytes > size_ - offset) return Error::FileReadFailed;
    if (bytes) std::memcpy(dst, data_ + offset, bytes);
    return Error::Ok;
  }

 private:
  const uint8_t* data_;
  size_t size_;
};

}  // namespace triage
