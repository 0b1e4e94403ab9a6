#include "triage/gpu/stream_io.h"

#include <algorithm>
#include <cstring>

#include "triage/assert.h"
#include "triage/platform/clock.h"
#include "triage/platform/threads.h"

namespace triage::gpu {

Error StreamIo::init(const PackReader& pack, const uint8_t* used, uint32_t workers, uint64_t staging_bytes,
                     uint64_t per_frame_bytes) {
  shutdown();
  if (workers == 0 || workers > kMaxWorkers) return Error::InvalidArgument;
  uint64_t largest = 0;
  for (uint32_t t = 0; t < pack.texture_count(); ++t)
    if (!used || used[t])
      for (uint32_t f = 0; f < pack.texture(t).format_count; ++f)
        largest = std::max<uint64_t>(largest, pack.level(t, f, 0).raw_bytes);
  // The default holds a frame's uploads and the largest level beyond them, so that the reads
  // ahead never leave a frame's upload budget unspent.
  if (staging_bytes == 0) staging_bytes = std::max<uint64_t>({2 * largest, per_frame_bytes + largest, 64});
  if (staging_bytes < largest) return Error::StagingTooSmall;
  // One block: the ring, then each worker's decoder (zstd workspace, compressed-frame buffer).
  uint64_t stored = 1;
  for (uint32_t t = 0; t < pack.texture_count(); ++t)
    if (!used || used[t])
      for (uint32_t f = 0; f < pack.texture(t).format_count; ++f)
        for (uint32_t l = 0; l < pack.texture(t).level_count; ++l)
          stored = std::max<uint64_t>(stored, pack.level(t, f, l).stored_bytes);
  const uint64_t per_decoder = stored + PackReader::decoder_workspace_bytes() + 256;
  memory_bytes_ = staging_bytes + 64 + workers * per_decoder;
  memory_.reset(new (std::nothrow) uint8_t[memory_bytes_]);
  if (!memory_) return Error::ArenaFull;
  std::memset(memory_.get(), 0, memory_bytes_);  // committed now, not page by page as the ring first wraps
  LinearArena arena(memory_.get(), memory_bytes_);
  ring_ = static_cast<uint8_t*>(arena.allocate(staging_bytes, 16));
  if (!ring_) return Error::ArenaFull;
  for (uint32_t w = 0; w < workers; ++w)
    if (Error e = pack.make_decoder(arena, used, &decoders_[w]); e != Error::Ok) return e;
  pack_ = &pack;
  ring_bytes_ = staging_bytes;
  ring_head_ = ring_tail_ = 0;
  head_ = count_ = next_queued_ = taken_ = 0;
  stop_ = false;
  busy_ns_.store(0, std::memory_order_relaxed);
  for (uint32_t w = 0; w < workers; ++w) threads_[w] = std::thread([this, w] { work(w); });
  worker_count_ = workers;
  return Error::Ok;
}

void StreamIo::shutdown() {
  if (!worker_count_) return;
  {
    std::lock_guard<std::mutex> lk(mutex_);
    stop_ = true;
  }
  work_cv_.notify_all();
  for (uint32_t w = 0; w < worker_count_; ++w) threads_[w].join();
  worker_count_ = 0;
  count_ = taken_ = 0;
}

bool StreamIo::allocate(uint64_t bytes, uint64_t* offset, uint64_t* end) {
  // Virtual offsets grow without bound; a region never straddles the ring's end.
  if (ring_head_ == ring_tail_) ring_head_ = ring_tail_ = 0;  // empty: start again at the beginning
  uint64_t start = ring_tail_;
  if (start % ring_bytes_ + bytes > ring_bytes_) start += ring_bytes_ - start % ring_bytes_;
  if (start + bytes - ring_head_ > ring_bytes_) return false;
  *offset = start;
  *end = start + bytes;
  ring_tail_ = *end;
  return true;
}

void StreamIo::work(uint32_t w) {
  (void)platform::make_background_thread();  // it must not preempt the frame thread that wakes it
  std::unique_lock<std::mutex> lk(mutex_);
  for (;;) {
    Entry* e = nullptr;
    work_cv_.wait(lk, [&] {
      if (stop_) return true;
      // Requests cancelled while queued are passed over (no staging, nothing read).
      while (next_queued_ < count_ &&
             entries_[(head_ + next_queued_) % kMaxRequests].state == State::Cancelled)
        ++next_queued_;
      if (next_queued_ >= count_) return false;
      Entry& q = entries_[(head_ + next_queued_) % kMaxRequests];
      if (!allocate(q.bytes, &q.offset, &q.ring_end)) return false;
      q.staged = true;
      e = &q;
      return true;
    });
    if (stop_) return;
    e->state = State::Reading;
    ++next_queued_;
    const IoRequest req = e->req;
    uint8_t* dst = ring_ + e->offset % ring_bytes_;
    const size_t bytes = size_t(e->bytes);
    lk.unlock();
    const uint64_t t0 = platform::monotonic_ns();
    const Error err = pack_->read_level_with(decoders_[w], req.texture, req.format, req.level, dst, bytes);
    busy_ns_.fetch_add(platform::monotonic_ns() - t0, std::memory_order_relaxed);
    lk.lock();
    e->error = err;
    e->state = e->cancel ? State::Cancelled : State::Done;
    done_cv_.notify_all();
  }
}

Error StreamIo::submit(const IoRequest& r) {
  if (!worker_count_) return Error::InvalidState;
  if (r.texture >= pack_->texture_count() || r.format >= pack_->texture(r.texture).format_count ||
      r.level >= pack_->texture(r.texture).level_count)
    return Error::InvalidArgument;
  {
    std::lock_guard<std::mutex> lk(mutex_);
    if (count_ == kMaxRequests) return Error::ContainerFull;
    Entry& e = entries_[(head_ + count_) % kMaxRequests];
    e = Entry{};
    e.req = r;
    e.bytes = pack_->level(r.texture, r.format, r.level).raw_bytes;
    ++count_;
  }
  work_cv_.notify_one();
  return Error::Ok;
}

void StreamIo::cancel_from(uint32_t i) {
  std::lock_guard<std::mutex> lk(mutex_);
  TRIAGE_ASSERT(i >= taken_, "a request taken is retired, not cancelled");
  if (i >= count_) return;
  for (uint32_t k = i; k < std::min(next_queued_, count_); ++k) {
    Entry& e = entries_[(head_ + k) % kMaxRequests];
    if (e.state == State::Reading) e.cancel = true;
    if (e.state == State::Done) e.state = State::Cancelled;
  }
  count_ = std::max(i, next_queued_);  // queued ones have no staging yet: dropped
}

void StreamIo::cancel(uint32_t i) {
  std::lock_guard<std::mutex> lk(mutex_);
  TRIAGE_ASSERT(i >= taken_, "a request taken is retired, not cancelled");
  if (i >= count_) return;
  Entry& e = entries_[(head_ + i) % kMaxRequests];
  if (e.state == State::Reading) {
    e.cancel = true;
  } else {
    e.state = State::Cancelled;  // queued (the workers pass it over) or finished
  }
}

bool StreamIo::cancelled(uint32_t i) const {
  std::lock_guard<std::mutex> lk(mutex_);
  const Entry& e = entries_[(head_ + i) % kMaxRequests];
  return e.state == State::Cancelled || e.cancel;
}

void StreamIo::drop_cancelled_head() {
  while (count_ > 0) {
    Entry& e = entries_[head_];
    if (e.state != State::Cancelled) return;
    if (e.staged) ring_head_ = e.ring_end;
    head_ = (head_ + 1) % kMaxRequests;
    --count_;
    if (next_queued_ > 0) --next_queued_;
    if (taken_ > 0) --taken_;
  }
}

bool StreamIo::head(Head* out, bool wait) {
  std::unique_lock<std::mutex> lk(mutex_);
  for (;;) {
    const uint32_t before = count_;
    drop_cancelled_head();
    if (count_ != before) work_cv_.notify_all();  // staging freed
    // Cancelled requests after the taken ones are passed over once no worker writes them;
    // they are retired when they reach the front.
    taken_ = first_live(taken_);
    if (taken_ >= count_) return false;
    const Entry& e = entries_[(head_ + taken_) % kMaxRequests];
    if (e.state == State::Done) {
      out->req = e.req;
      out->data = ring_ + e.offset % ring_bytes_;
      out->error = e.error;
      return true;
    }
    if (!wait) return false;
    done_cv_.wait(lk);
  }
}

uint32_t StreamIo::first_live(uint32_t i) const {
  while (i < count_ && entries_[(head_ + i) % kMaxRequests].state == State::Cancelled) ++i;
  return i;
}

bool StreamIo::head_ready() const {
  std::lock_guard<std::mutex> lk(mutex_);
  const uint32_t i = first_live(taken_);
  return i < count_ && entries_[(head_ + i) % kMaxRequests].state == State::Done;
}

void StreamIo::take_head() {
  std::lock_guard<std::mutex> lk(mutex_);
  TRIAGE_ASSERT(taken_ < count_ && entries_[(head_ + taken_) % kMaxRequests].state == State::Done,
                "the head taken is the finished one head() gave");
  ++taken_;
}

void StreamIo::retire_head() {
  {
    std::lock_guard<std::mutex> lk(mutex_);
    if (count_ == 0) return;
    Entry& e = entries_[head_];
    TRIAGE_ASSERT(e.state == State::Done || e.state == State::Cancelled, "only a finished head retires");
    if (e.staged) ring_head_ = e.ring_end;
    head_ = (head_ + 1) % kMaxRequests;
    --count_;
    if (next_queued_ > 0) --next_queued_;
    if (taken_ > 0) --taken_;
    drop_cancelled_head();
  }
  work_cv_.notify_all();
}

}  // namespace triage::gpu
