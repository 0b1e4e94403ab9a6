#include "triage/residency_machine.h"

#include <algorithm>

#include "triage/texture_manager.h"

namespace triage {

namespace {
uint32_t wanted_level(const TextureResidency& r, uint32_t want) {
  return std::min(approx_level(want), r.last);
}
}  // namespace

bool residency_abandons(const TextureResidency& r, uint32_t want) {
  if (!r.filling()) return false;
  if (r.read_failed || want == TextureManager::kNotVisible || approx_format(want) != r.next.format)
    return true;
  const uint32_t wj = wanted_level(r, want);
  return r.next.format != r.cur.format ? wj != r.next.base : wj > r.next.base;
}

uint32_t residency_shrinks_to(const TextureResidency& r, uint32_t want, uint32_t no_larger) {
  if (!r.cur.held || r.next.held || want == TextureManager::kNotVisible) return kNoStep;
  if (approx_format(want) != r.cur.format) {  // before a change to a smaller format
    if (!r.copy_image || r.read_failed || no_larger == kNoStep) return kNoStep;
    return no_larger > r.cur.base ? no_larger : kNoStep;
  }
  // (a failed texture still gives back what it holds beyond its target: a GPU copy, no read)
  const uint32_t wj = wanted_level(r, want);
  return wj > r.cur.base ? wj : kNoStep;
}

ResidencyReads residency_reads(const TextureResidency& r, uint32_t want) {
  ResidencyReads out;
  if (r.read_failed || want == TextureManager::kNotVisible) return out;
  const uint32_t f = approx_format(want);
  uint32_t j = wanted_level(r, want);
  const StorageRecord& c = r.cur;
  const StorageRecord& n = r.next;
  if (n.held) {                     // a replacement under way
    if (n.format != f) return out;  // (another format: abandoned first)
    if (!r.filling()) {
      j = std::max(j, n.base);  // finer than it holds: after its swap
    } else {
      if (n.base < j) return out;  // (abandoned first)
      j = n.base;                  // (a refill coarser than wanted: the rest after its swap)
    }
    if (j >= n.issued) return out;
    out = ResidencyReads{ResidencyReads::Replacement, f, n.issued, j};
    return out;
  }
  if (f == c.format && (r.copy_image || j >= c.base)) {
    if (j >= c.issued) return out;  // issued already (or a shrink: no reads)
    out = ResidencyReads{j < c.base ? ResidencyReads::Grow : ResidencyReads::Working, f, c.issued, j};
    return out;
  }
  // another format, or finer in this one without copy-image: every level into new storage
  out = ResidencyReads{ResidencyReads::Replace, f, r.last + 1, j};
  return out;
}

ResidencyTake residency_take(const TextureResidency& r, uint32_t f, uint32_t l, uint32_t want) {
  ResidencyTake out;
  const uint32_t wj = wanted_level(r, want);
  if (r.read_failed || want == TextureManager::kNotVisible || f != approx_format(want) || l < wj) return out;
  const StorageRecord& c = r.cur;
  const StorageRecord& n = r.next;
  if (r.filling()) {  // a change of format or a refill under way
    if (f == n.format && l >= n.base && l + 1 == n.issued) out.kind = ResidencyTake::Replacement;
    return out;
  }
  if (f == c.format && (r.copy_image || wj >= c.base)) {
    const StorageRecord& w = r.working();
    if (l + 1 != w.issued) return out;  // issued already, or out of order
    if (l < w.base) {  // finer than the storage holds: new storage from wj, kept levels copied
      out.kind = ResidencyTake::Grow;
      out.base = wj;
      return out;
    }
    out.kind = ResidencyTake::Working;
    return out;
  }
  // another format, or a refill: its storage is made when its coarsest level arrives (not while
  // copies in this format are under way)
  if (n.held || l != r.last) return out;
  out.kind = ResidencyTake::Replace;
  out.base = wj;
  out.refill = f == c.format;
  return out;
}

bool residency_replacement_sampled(const TextureResidency& r, bool early) {
  return r.filling() && (r.next.first == r.next.base || (early && r.next.first <= r.cur.first));
}

}  // namespace triage
