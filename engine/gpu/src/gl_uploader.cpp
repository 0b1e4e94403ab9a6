#include "triage/gpu/gl_uploader.h"

#include <GLES3/gl32.h>

#include <algorithm>

#include "triage/pack_format.h"
#include "triage/platform/clock.h"
#include "triage/platform/gl_check.h"
#include "triage/platform/threads.h"

namespace triage::gpu {

namespace {
// A batch's uploads, at most (GlUploader::kBatchCommands: its commands).
constexpr uint64_t kBatchBytes = 512 * 1024;
// With nothing to run, the thread waits for its oldest fence this long at a time before it
// looks for new commands again: a command issued meanwhile waits at most this for the thread.
// Rule: well under a frame (33 ms at 30 fps) and under the frame's 2 ms texture slice, so that
// what a frame issues starts within the frame; not measured against other values.
constexpr uint64_t kFenceWaitNs = 1'000'000;
// The upload thread's calls each carry at most this many bytes (at least a row). Measured with
// whole levels a call: the frame thread's own texture calls stalled up to 5 ms while this thread
// was inside one (Mesa serialises texture work across a share group; llvmpipe decodes ASTC
// inside the call).
constexpr uint64_t kCallBytes = 16 * 1024;
}  // namespace

Error GlUploader::init(bool threaded, uint64_t unpack_bytes, GpuMemory& gpu, std::string* why_inline) {
  shutdown();
  gpu_ = &gpu;
  issued_ = woken_ = 0;
  done_.store(0, std::memory_order_relaxed);
  ran_.store(0, std::memory_order_relaxed);
  busy_ns_.store(0, std::memory_order_relaxed);
  error_.store(0, std::memory_order_relaxed);
  for (double& c : ns_per_byte_) c = 50.0;  // a cautious first guess; measured from the first upload on
  if (threaded) {
    std::string detail;
    if (shared_.create_from_current(&detail) == Error::Ok) {
      stop_ = started_ = start_failed_ = false;
      thread_ = std::thread([this] { work(); });
      std::unique_lock<std::mutex> lk(mutex_);
      done_cv_.wait(lk, [&] { return started_; });
      if (start_failed_) {
        lk.unlock();
        thread_.join();
        shared_.destroy();
        detail = "the shared context could not be made current on the upload thread";
      } else {
        running_ = true;
      }
    }
    if (!running_ && why_inline) *why_inline = detail;
  }
  if (running_) return Error::Ok;
  pbo_bytes_ = std::max<uint64_t>(unpack_bytes, 256 * 1024);
  if (!gpu.fits(GpuBudget::Buffers, kUnpackBuffers * pbo_bytes_)) return Error::GpuMemoryFull;
  GL_CHECK(glGenBuffers(kUnpackBuffers, pbo_));
  for (GLuint b : pbo_) {
    GL_CHECK(glBindBuffer(GL_PIXEL_UNPACK_BUFFER, b));
    GL_CHECK(glBufferData(GL_PIXEL_UNPACK_BUFFER, GLsizeiptr(pbo_bytes_), nullptr, GL_STREAM_DRAW));
    if (Error e = gpu.charge(GpuKind::Buffer, b, GpuBudget::Buffers, pbo_bytes_); e != Error::Ok) return e;
  }
  GL_CHECK(glBindBuffer(GL_PIXEL_UNPACK_BUFFER, 0));
  return Error::Ok;
}

void GlUploader::shutdown() {
  if (running_) {
    {
      std::lock_guard<std::mutex> lk(mutex_);
      stop_ = true;
    }
    work_cv_.notify_all();
    thread_.join();  // (it runs what was issued first)
    running_ = false;
    shared_.destroy();
  }
  for (GLuint& b : pbo_)
    if (b) {
      if (gpu_) gpu_->release(GpuKind::Buffer, b);
      glDeleteBuffers(1, &b);
      b = 0;
    }
  gpu_ = nullptr;
}

bool GlUploader::run(const GlTransfer& c) {
  switch (c.op) {
    case GlTransfer::Op::Storage:
      glBindTexture(GL_TEXTURE_2D, c.tex);
      glTexStorage2D(GL_TEXTURE_2D, GLsizei(c.levels), c.internal_format, GLsizei(c.width),
                     GLsizei(c.height));
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_BASE_LEVEL, GLint(c.level));
      break;
    case GlTransfer::Op::Copy:
      glCopyImageSubData(c.src, GL_TEXTURE_2D, GLint(c.src_level), 0, 0, 0, c.tex, GL_TEXTURE_2D,
                         GLint(c.level), 0, 0, 0, GLsizei(c.width), GLsizei(c.height), 1);
      break;
    case GlTransfer::Op::Upload: {
      glBindTexture(GL_TEXTURE_2D, c.tex);
      if (!running_) {  // inline: through the next unpack buffer (orphaned, then filled), one call
        glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
        glBindBuffer(GL_PIXEL_UNPACK_BUFFER, pbo_[pbo_next_]);
        pbo_next_ = (pbo_next_ + 1) % kUnpackBuffers;
        glBufferData(GL_PIXEL_UNPACK_BUFFER, GLsizeiptr(pbo_bytes_), nullptr, GL_STREAM_DRAW);
        glBufferSubData(GL_PIXEL_UNPACK_BUFFER, 0, GLsizeiptr(c.bytes), c.data);
        upload(c, c.y, c.height, c.bytes, nullptr);
        glBindBuffer(GL_PIXEL_UNPACK_BUFFER, 0);
        break;
      }
      // From client memory, a few rows a call.
      const uint64_t row = c.row_bytes ? c.row_bytes : c.bytes;
      const uint64_t rows_per_call = std::max<uint64_t>(1, kCallBytes / std::max<uint64_t>(row, 1));
      for (uint64_t done = 0; done < c.bytes;) {
        const uint64_t bytes = std::min(c.bytes - done, rows_per_call * row);
        const uint32_t y = c.y + uint32_t(done / row) * c.block_height;
        const uint32_t h = std::min<uint32_t>(c.y + c.height, y + uint32_t(bytes / row) * c.block_height) - y;
        upload(c, y, h, bytes, c.data + done);
        done += bytes;
      }
      break;
    }
  }
  return glGetError() == GL_NO_ERROR;
}

void GlUploader::upload(const GlTransfer& c, uint32_t y, uint32_t height, uint64_t bytes,
                        const uint8_t* src) {
  if (pack::format_compressed(c.code)) {
    glCompressedTexSubImage2D(GL_TEXTURE_2D, GLint(c.level), 0, GLint(y), GLsizei(c.width), GLsizei(height),
                              c.internal_format, GLsizei(bytes), src);
  } else {
    glTexSubImage2D(GL_TEXTURE_2D, GLint(c.level), 0, GLint(y), GLsizei(c.width), GLsizei(height), GL_RGBA,
                    GL_UNSIGNED_BYTE, src);
  }
}

Error GlUploader::issue(const GlTransfer& c, uint64_t* seq) {
  if (!gpu_) return Error::InvalidState;
  if (!running_) {
    if (c.op == GlTransfer::Op::Upload && c.bytes > pbo_bytes_) return Error::InvalidArgument;
    const uint64_t t0 = platform::monotonic_ns();
    const bool ok = run(c);
    if (c.op == GlTransfer::Op::Upload && c.bytes) {
      const double ns = double(platform::monotonic_ns() - t0) / double(c.bytes);
      double& m = ns_per_byte_[c.code < kCodes ? c.code : 0];
      m = 0.5 * m + 0.5 * std::max(ns, 0.01);
    }
    ran_.store(issued_ + 1, std::memory_order_release);
    done_.store(++issued_, std::memory_order_release);
    if (seq) *seq = issued_;
    return ok ? Error::Ok : Error::GlError;
  }
  {
    std::lock_guard<std::mutex> lk(mutex_);
    if (issued_ - done_.load(std::memory_order_relaxed) >= kMaxCommands) return Error::ContainerFull;
    ring_[issued_ % kMaxCommands] = c;
    ++issued_;
  }
  if (issued_ - woken_ >= kMaxCommands / 2) kick();  // (otherwise woken once by the caller's kick())
  if (seq) *seq = issued_;
  return Error::Ok;
}

void GlUploader::kick() {
  if (!running_ || woken_ == issued_) return;
  woken_ = issued_;
  work_cv_.notify_one();
}

void GlUploader::wait(uint64_t seq) {
  if (!running_ || done() >= seq) return;
  kick();
  std::unique_lock<std::mutex> lk(mutex_);
  done_cv_.wait(lk, [&] { return done_.load(std::memory_order_relaxed) >= seq; });
}

void GlUploader::work() {
  (void)platform::make_background_thread();  // it must not preempt the frame thread that wakes it
  const bool ok = shared_.make_current();
  {
    std::lock_guard<std::mutex> lk(mutex_);
    started_ = true;
    start_failed_ = !ok;
  }
  done_cv_.notify_all();
  if (!ok) return;
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  // A command counts done once the fence after its batch has signalled (complete for every
  // context). The thread does not wait for that while it has commands to run: waiting on each
  // batch's fence, with llvmpipe's rasterizer threads busy on the frame, held the streaming to
  // 0.6 MiB a frame of a 4 MiB budget (gallery-x10 at an eighth, 5 fps, docs/results.md "The
  // upload thread's fences"). The fences are polled in order; the thread blocks on the oldest
  // only when it has nothing else to run or kMaxFences are out.
  struct Pending {
    GLsync fence;
    uint64_t upto;
  };
  Pending pending[kMaxFences];
  uint32_t pending_head = 0, pending_n = 0;
  uint64_t ran = done_.load(std::memory_order_relaxed);  // commands run; done_ once fenced
  std::unique_lock<std::mutex> lk(mutex_);
  for (;;) {
    if (pending_n == 0) {
      work_cv_.wait(lk, [&] { return stop_ || issued_ > ran; });
      if (issued_ == ran) break;  // (stop_, and nothing left to run)
    }
    const uint64_t avail = issued_;
    lk.unlock();
    const uint64_t t0 = platform::monotonic_ns();
    uint64_t now_done = 0;
    if (avail > ran && pending_n < kMaxFences) {
      const uint64_t last = std::min(avail, ran + kBatchCommands);
      uint64_t s = ran + 1, bytes = 0;
      for (; s <= last && bytes < kBatchBytes; ++s) {
        const GlTransfer& c = ring_[(s - 1) % kMaxCommands];
        if (!run(c)) error_.store(1, std::memory_order_release);
        bytes += c.op == GlTransfer::Op::Upload ? c.bytes : 0;
      }
      glBindTexture(GL_TEXTURE_2D, 0);  // (a texture the frame thread deletes is not kept alive here)
      ran = s - 1;
      ran_.store(ran, std::memory_order_release);
      if (GLsync f = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0)) {
        glFlush();  // (the fence reaches the GPU: a poll can see it signal)
        pending[(pending_head + pending_n++) % kMaxFences] = Pending{f, ran};
      } else {
        glFinish();
        for (uint32_t k = 0; k < pending_n; ++k) glDeleteSync(pending[(pending_head + k) % kMaxFences].fence);
        pending_n = 0;
        now_done = ran;
      }
    }
    const bool block = avail == ran || pending_n == kMaxFences;  // nothing else to run meanwhile
    busy_ns_.fetch_add(platform::monotonic_ns() - t0, std::memory_order_relaxed);
    while (pending_n > 0) {
      const Pending& p = pending[pending_head];
      const GLenum st = glClientWaitSync(p.fence, 0, block ? kFenceWaitNs : 0);
      if (st != GL_ALREADY_SIGNALED && st != GL_CONDITION_SATISFIED) break;
      glDeleteSync(p.fence);
      now_done = p.upto;
      pending_head = (pending_head + 1) % kMaxFences;
      --pending_n;
    }
    lk.lock();
    if (now_done) {
      done_.store(now_done, std::memory_order_release);
      done_cv_.notify_all();
    }
  }
  lk.unlock();
  shared_.release_current();
}

}  // namespace triage::gpu
