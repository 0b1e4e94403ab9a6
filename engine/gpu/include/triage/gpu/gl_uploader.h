// The GL side of texture streaming (docs/budgets.md "Streaming off the frame thread"): the
// streamer's storage creations, GPU copies and level uploads, as commands run in
// the order issued. By default they run on an upload thread, started at init, with its own
// GLES context in the frame context's share group (platform/shared_gl.h): what the driver
// does inside those calls (llvmpipe decodes ASTC blocks, commits storage, copies texels: all
// CPU) leaves the frame thread, which only issues commands and later sees them done. Each
// batch the thread runs ends with a fence, and a command counts done() once its batch's fence
// has signalled, so it is complete for every context (GLES 3.2 §5.3: the frame thread then binds the texture again
// before it samples it). Where no shared context can be made (not EGL), or the engine
// description says upload_on_frame_thread, every command runs inline in issue(), on the
// caller's context, uploads through pixel-unpack buffers; done() is then always issued().
//
// No heap after init: the command ring is a fixed array. The frame thread alone issues.
#pragma once

#include <GLES3/gl3.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include "triage/error.h"
#include "triage/gpu_memory.h"
#include "triage/platform/shared_gl.h"

namespace triage::gpu {

struct GlTransfer {
  enum class Op : uint8_t {
    Storage,  // tex: glTexStorage2D(levels, internal_format, width, height), sampler state, base level
    Copy,     // glCopyImageSubData: src level src_level -> tex level `level`, width x height
    Upload,   // tex level `level`, rows y..y+height of `width`: bytes of `data` (client memory
              // that stays valid until the command is done), compressed or RGBA8
  };
  Op op = Op::Upload;
  uint8_t code = 0;  // Upload: the pack format code (compressed or not; the inline path's cost per format)
  GLuint tex = 0, src = 0;
  GLenum internal_format = 0;
  uint32_t levels = 0, level = 0, src_level = 0;
  uint32_t y = 0, width = 0, height = 0;
  uint32_t block_height = 1;  // Upload: texel rows per row of `row_bytes` (4 for ASTC 4x4, ...)
  uint64_t row_bytes = 0;     // Upload: bytes of one such row (0: one call for all of it)
  uint64_t bytes = 0;
  const uint8_t* data = nullptr;
};

class GlUploader {
 public:
  static constexpr uint32_t kMaxCommands = 1024;
  // A batch the upload thread runs before its fence, at most: enough to amortise the fence,
  // small enough that the frame thread sees levels done as they finish (or 512 KiB uploaded).
  static constexpr uint32_t kBatchCommands = 16;
  // Batches whose fence has not signalled yet, at most (the upload thread then waits): as many
  // as the ring holds in full batches.
  static constexpr uint32_t kMaxFences = kMaxCommands / kBatchCommands;
  ~GlUploader() { shutdown(); }

  // On the frame thread, its context current. `threaded`: try the upload thread (when it
  // cannot start, inline, and `why_inline` says why). `unpack_bytes`: the inline path's
  // pixel-unpack buffers (3, charged to `gpu`'s buffers budget), at least the widest row.
  [[nodiscard]] Error init(bool threaded, uint64_t unpack_bytes, GpuMemory& gpu, std::string* why_inline);
  // Waits for every command, stops the thread, frees the buffers and the shared context.
  void shutdown();
  bool threaded() const { return running_; }

  // Issues a command; its sequence number (from 1) in *seq. Inline: runs it now (GlError when
  // GL reports one). Threaded: ContainerFull when kMaxCommands are not done yet.
  [[nodiscard]] Error issue(const GlTransfer& c, uint64_t* seq = nullptr);
  uint64_t issued() const { return issued_; }
  // Wakes the upload thread for what was issued since the last kick (once a frame's streaming
  // has issued its commands: one wake-up, not one per command; half a ring also wakes it).
  void kick();
  // Commands 1..done() are complete.
  uint64_t done() const { return done_.load(std::memory_order_acquire); }
  // Commands 1..ran() have been run: their GL calls have returned, so the client memory an
  // upload named is no longer read (GLES 3.0 §3.7.2: the data is taken when the call is made),
  // though the other contexts may not see the result until done(). done() <= ran().
  uint64_t ran() const { return ran_.load(std::memory_order_acquire); }
  // Blocks until command `seq` is complete (deterministic runs, loads that wait).
  void wait(uint64_t seq);
  void wait_all() { wait(issued_); }
  uint32_t free_slots() const { return kMaxCommands - uint32_t(issued_ - done()); }
  // The upload thread's time running commands since init, its waits for fences left out (0
  // inline: that time is the caller's).
  uint64_t busy_ns() const { return busy_ns_.load(std::memory_order_relaxed); }
  // A GL error the upload thread met (Ok until then); the commands after it still ran.
  Error error() const { return error_.load(std::memory_order_acquire) ? Error::GlError : Error::Ok; }
  // The inline path's measured cost of uploads, nanoseconds per byte, per format code.
  double ns_per_byte(uint32_t code) const { return ns_per_byte_[code < kCodes ? code : 0]; }
  // The largest Upload one command may carry (inline: an unpack buffer; threaded: any).
  uint64_t max_upload_bytes() const { return running_ ? ~0ull : pbo_bytes_; }

 private:
  static constexpr uint32_t kCodes = 16;
  static constexpr uint32_t kUnpackBuffers = 3;
  bool run(const GlTransfer& c);  // on the context current on this thread
  // One glTexSubImage2D / glCompressedTexSubImage2D of rows [y, y + height) from `src`.
  void upload(const GlTransfer& c, uint32_t y, uint32_t height, uint64_t bytes, const uint8_t* src);
  void work();

  GpuMemory* gpu_ = nullptr;
  platform::SharedGl shared_;
  std::thread thread_;
  bool running_ = false;
  GlTransfer ring_[kMaxCommands];
  uint64_t issued_ = 0, woken_ = 0;
  std::atomic<uint64_t> done_{0}, ran_{0};
  std::atomic<uint64_t> busy_ns_{0};
  std::atomic<int> error_{0};
  bool stop_ = false, started_ = false, start_failed_ = false;
  std::mutex mutex_;
  std::condition_variable work_cv_, done_cv_;
  GLuint pbo_[kUnpackBuffers] = {};
  uint64_t pbo_bytes_ = 0;
  uint32_t pbo_next_ = 0;
  double ns_per_byte_[kCodes] = {};
};

}  // namespace triage::gpu
