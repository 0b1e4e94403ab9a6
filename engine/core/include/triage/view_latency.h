// Latency and pop as the player sees them [ours, issue 36; docs/evaluation.md]: for every
// texture that comes on screen — into the frame's own view, not the ID map's predicted and
// widened one — the frames from the first frame that shows it until the first frame drawn
// with its wanted level resident (0: it was ready when it came into view); and per frame,
// the textures on screen shown coarser than wanted. A texture that leaves the view before
// its level comes is no sample. Each frame's residency is known when it is drawn (record);
// what it showed comes frames later, from a read-back (observe), and is matched with the
// residency of the last kRing frames kept here. No GL: the engine's view probe
// (gpu::ResidencyOptions::view_probe) feeds it.
#pragma once

#include <cstdint>
#include <vector>

#include "triage/error.h"

namespace triage {

class ViewLatency {
 public:
  static constexpr uint32_t kRing = 8;     // frames of residency kept for the late read-backs
  static constexpr uint32_t kBins = 1024;  // the histogram's bins: k frames, the last k or more
  struct Counts {
    uint32_t samples = 0, max = 0;    // textures that reached their level, and the largest wait
    uint32_t visible = 0, below = 0;  // an observed frame's textures on screen, those below their level
    uint32_t observed = 0;            // frames observed (0 or 1 a call)
  };
  // At init (it allocates). InvalidArgument: no textures.
  [[nodiscard]] Error init(uint32_t textures);
  // Frame `frame` is drawn with ok[t] = 1 where texture t's wanted level is resident. Frames
  // in increasing order. Textures waiting on screen that are ready now are samples.
  void record(uint64_t frame, const uint8_t* ok, Counts* out);
  // Frame `frame` showed on[t] = 1 where texture t has pixels: after record(frame), frames in
  // increasing order (one skipped keeps what the last observed showed). False, nothing
  // counted, when the frame is out of order or older than the last kRing recorded (its
  // residency is gone; counted in dropped()).
  bool observe(uint64_t frame, const uint8_t* on, Counts* out);
  // Every sample since init, by its frames (bin k: k frames; the last bin: kBins - 1 or more).
  const uint32_t* histogram() const { return hist_.data(); }
  uint64_t dropped() const { return dropped_; }
  // Textures on screen still waiting for their level (no sample yet).
  uint32_t waiting() const;

 private:
  static constexpr uint64_t kNone = ~0ull;
  void sample(uint32_t frames, Counts* out);
  uint32_t n_ = 0;
  std::vector<uint8_t> ok_;      // [kRing][n]: residency at frame f in row f % kRing
  std::vector<uint8_t> on_;      // [n]: on screen in the last observed frame
  std::vector<uint64_t> since_;  // [n]: the frame it came on screen, waiting for its level; kNone
  std::vector<uint32_t> hist_;   // [kBins]
  uint64_t recorded_ = kNone;    // the last frame recorded
  uint64_t observed_ = kNone;    // the last frame observed
  uint64_t dropped_ = 0;
};

}  // namespace triage
