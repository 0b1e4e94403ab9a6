#include "triage/view_latency.h"

#include <algorithm>
#include <cstddef>

#include "triage/assert.h"

namespace triage {

Error ViewLatency::init(uint32_t textures) {
  if (!textures) return Error::InvalidArgument;
  n_ = textures;
  ok_.assign(size_t(kRing) * textures, 0);
  on_.assign(textures, 0);
  since_.assign(textures, kNone);
  hist_.assign(kBins, 0);
  recorded_ = observed_ = kNone;
  dropped_ = 0;
  return Error::Ok;
}

void ViewLatency::sample(uint32_t frames, Counts* out) {
  ++hist_[std::min(frames, kBins - 1u)];
  ++out->samples;
  out->max = std::max(out->max, frames);
}

void ViewLatency::record(uint64_t frame, const uint8_t* ok, Counts* out) {
  TRIAGE_ASSERT(recorded_ == kNone || frame > recorded_, "frames recorded in increasing order");
  std::copy(ok, ok + n_, ok_.begin() + std::ptrdiff_t((frame % kRing) * n_));
  recorded_ = frame;
  for (uint32_t t = 0; t < n_; ++t) {
    if (since_[t] == kNone || !ok[t]) continue;
    sample(uint32_t(std::min<uint64_t>(frame - since_[t], ~0u)), out);
    since_[t] = kNone;
  }
}

bool ViewLatency::observe(uint64_t frame, const uint8_t* on, Counts* out) {
  if (recorded_ == kNone || frame > recorded_ || recorded_ - frame >= kRing ||
      (observed_ != kNone && frame <= observed_)) {
    ++dropped_;
    return false;
  }
  observed_ = frame;
  ++out->observed;
  const uint8_t* ok = ok_.data() + (frame % kRing) * n_;
  for (uint32_t t = 0; t < n_; ++t) {
    if (!on[t]) {
      since_[t] = kNone;  // left the view (or never came): no sample
      on_[t] = 0;
      continue;
    }
    ++out->visible;
    out->below += ok[t] ? 0u : 1u;
    if (on_[t]) continue;  // on screen already: waiting or sampled
    on_[t] = 1;
    // Came into view at `frame`: the first frame since drawn with its level, if one was.
    since_[t] = frame;
    for (uint64_t g = frame; g <= recorded_; ++g) {
      if (!ok_[(g % kRing) * n_ + t]) continue;
      sample(uint32_t(g - frame), out);
      since_[t] = kNone;
      break;
    }
  }
  return true;
}

uint32_t ViewLatency::waiting() const {
  uint32_t w = 0;
  for (uint64_t s : since_) w += s != kNone ? 1u : 0u;
  return w;
}

}  // namespace triage
