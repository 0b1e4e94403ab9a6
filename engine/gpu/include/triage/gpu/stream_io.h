// Texture streaming's I/O (docs/budgets.md "Streaming off the frame thread"): a fixed pool
// of worker threads, started at init from the engine description (io_workers), read level
// frames from the pack, check them and decompress them into a preallocated staging ring; the
// frame thread only submits requests, takes finished levels and uploads them. No GL, no heap
// after init: the ring and the workers' decoders are one block allocated at init (load time;
// its size depends on the pack, so it is not carved from the engine's arenas), the request
// queue is a fixed array.
//
// Requests form one FIFO of at most kMaxRequests. A worker always takes the oldest queued
// request and its staging room in the same step, so requests are read, staged and finished
// in submission order, and the frame thread consumes them in that order: the ring is freed
// in the order it was filled and can never deadlock (every level fits the ring, checked at
// init: StagingTooSmall). The caller submits in its priority order (the manager's) and cancels
// what its plan no longer wants: a queued request is passed over by the workers (a suffix of
// them is dropped at once), a request being read finishes and is discarded when it reaches
// the head.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>

#include "triage/arena.h"
#include "triage/error.h"
#include "triage/pack_reader.h"

namespace triage::gpu {

struct IoRequest {
  uint32_t texture = 0, format = 0, level = 0;
  bool operator==(const IoRequest& o) const {
    return texture == o.texture && format == o.format && level == o.level;
  }
};

class StreamIo {
 public:
  static constexpr uint32_t kMaxRequests = 256;
  static constexpr uint32_t kMaxWorkers = 8;

  ~StreamIo() { shutdown(); }
  // `workers` threads (1..kMaxWorkers); the ring holds `staging_bytes` (0: twice the largest
  // level of the used textures, and at least `per_frame_bytes`, a frame's uploads, more than
  // that level). StagingTooSmall when a used level does not fit the ring.
  [[nodiscard]] Error init(const PackReader& pack, const uint8_t* used, uint32_t workers,
                           uint64_t staging_bytes, uint64_t per_frame_bytes = 0);
  // Bytes of the block init() allocated (ring and decoders).
  uint64_t memory_bytes() const { return memory_bytes_; }
  // Stops and joins the workers (what they were reading is dropped).
  void shutdown();
  bool running() const { return worker_count_ > 0; }

  // Frame thread. ContainerFull when the FIFO holds kMaxRequests.
  [[nodiscard]] Error submit(const IoRequest& r);
  // Requests in the FIFO (queued, being read, finished, not yet retired), and the i-th.
  uint32_t count() const { return count_; }
  IoRequest at(uint32_t i) const { return entries_[(head_ + i) % kMaxRequests].req; }
  // Requests i.. are no longer wanted (i >= taken()).
  void cancel_from(uint32_t i);
  // Request i (>= taken()) alone is no longer wanted (a queued one is skipped by the workers, one being
  // read is discarded when it finishes; either is retired when it reaches the head).
  void cancel(uint32_t i);
  // Request i is cancelled (it will never come back from head()).
  bool cancelled(uint32_t i) const;
  // The head: the oldest request not taken yet, once a worker has finished it (cancelled ones
  // are passed over): its request, its bytes (raw_bytes of the level) and its read's error.
  // False when there is none or it is not finished; with `wait`, blocks until it is
  // (deterministic runs and loads that ignore the frame budget).
  struct Head {
    IoRequest req;
    const uint8_t* data = nullptr;
    Error error = Error::Ok;
  };
  bool head(Head* out, bool wait);
  // head(), without waiting, would give a finished read (a look: nothing moves).
  bool head_ready() const;
  // The caller keeps the head's bytes until it retires it (its uploads are still running):
  // head() moves on to the next request. Requests taken: the first taken() of the FIFO.
  void take_head();
  uint32_t taken() const { return taken_; }
  // The oldest request's bytes (taken, or the head) are no longer needed: its staging is freed.
  void retire_head();

  // Nanoseconds the workers spent reading and decompressing, since init (all of them).
  uint64_t busy_ns() const { return busy_ns_.load(std::memory_order_relaxed); }
  uint64_t staging_bytes() const { return ring_bytes_; }
  uint32_t workers() const { return worker_count_; }

 private:
  enum class State : uint8_t { Queued, Reading, Done, Cancelled };
  struct Entry {
    IoRequest req;
    State state = State::Queued;
    bool cancel = false;    // set while Reading: discard when finished
    bool staged = false;    // holds ring room (offset, ring_end valid)
    uint64_t offset = 0;    // in the ring
    uint64_t bytes = 0;     // raw bytes
    uint64_t ring_end = 0;  // ring tail after this entry's allocation (freed up to it on retire)
    Error error = Error::Ok;
  };
  void work(uint32_t w);
  // Ring room for `bytes` at the tail (contiguous), or false. Caller holds the lock.
  bool allocate(uint64_t bytes, uint64_t* offset, uint64_t* end);
  // Retires cancelled, finished entries at the head. Caller holds the lock.
  void drop_cancelled_head();
  // The first request from FIFO position i on that is not cancelled (count_ when none); under mutex_.
  uint32_t first_live(uint32_t i) const;

  const PackReader* pack_ = nullptr;
  std::unique_ptr<uint8_t[]> memory_;
  uint64_t memory_bytes_ = 0;
  PackReader::LevelDecoder decoders_[kMaxWorkers];
  std::thread threads_[kMaxWorkers];
  uint32_t worker_count_ = 0;
  uint8_t* ring_ = nullptr;
  uint64_t ring_bytes_ = 0;
  // Ring: virtual offsets [ring_head_, ring_tail_) are held (byte v is ring_[v % size]); a
  // region never straddles the end, so the tail may skip to the next multiple of the size.
  uint64_t ring_head_ = 0, ring_tail_ = 0;
  Entry entries_[kMaxRequests];
  uint32_t head_ = 0, count_ = 0;
  uint32_t next_queued_ = 0;  // FIFO index (from head_) of the oldest queued entry
  uint32_t taken_ = 0;        // entries [0, taken_) are taken (or cancelled and passed over)
  bool stop_ = false;
  mutable std::mutex mutex_;
  std::condition_variable work_cv_, done_cv_;
  std::atomic<uint64_t> busy_ns_{0};
};

}  // namespace triage::gpu
