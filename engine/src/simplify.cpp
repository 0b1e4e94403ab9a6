#include "triage/simplify.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

namespace triage::simplify {

using radiosity::kNone;
using radiosity::luma;

namespace {
float child_mad(const std::vector<Element>& els, const Element& n, float parent_value,
                float (*value)(const Element&, const void*), const void* ctx) {
  float sum = 0;
  for (uint32_t c = n.first_child; c < n.first_child + 4; ++c)
    sum += std::fabs(value(els[c], ctx) - parent_value);
  return 0.25f * sum;
}
float y_of(const Element& e, const void*) { return luma(e.radiosity); }
float l_of(const Element& e, const void* ctx) {
  const auto* in = static_cast<const PerceptualInputs*>(ctx);
  return in->display.luminance_of_linear(in->exposure * luma(e.radiosity));
}
}  // namespace

std::vector<float> photometric_criterion(const std::vector<Element>& els) {
  std::vector<float> c(els.size(), 0.0f);
  for (size_t i = 0; i < els.size(); ++i) {
    const Element& n = els[i];
    if (n.leaf()) continue;
    const float b = luma(n.radiosity);
    const float db = child_mad(els, n, b, &y_of, nullptr);
    c[i] = b > 1e-12f ? db / b : (db > 0 ? 1e30f : 0.0f);
  }
  return c;
}

std::vector<float> perceptual_criterion(const std::vector<Element>& els, const PerceptualInputs& in) {
  std::vector<float> c(els.size(), 0.0f);
  for (size_t i = 0; i < els.size(); ++i) {
    const Element& n = els[i];
    if (n.leaf()) continue;
    const float l = l_of(n, &in);
    const float dl = child_mad(els, n, l, &l_of, &in);
    const float elev = in.elevation ? std::max(1.0f, in.elevation(n.polygon, n)) : 1.0f;
    c[i] = dl / (perception::tvi(l) * elev);
  }
  return c;
}

std::vector<uint32_t> collapse_order(const std::vector<Element>& els, const std::vector<float>& crit,
                                     std::vector<float>* keys_out) {
  // Keys bottom-up: children are created after their parent, so a reverse index walk visits
  // every child before its parent.
  std::vector<float> key(els.size(), 0.0f);
  for (size_t i = els.size(); i-- > 0;) {
    const Element& n = els[i];
    if (n.leaf()) continue;
    float k = crit[i];
    for (uint32_t c = n.first_child; c < n.first_child + 4; ++c)
      if (!els[c].leaf()) k = std::max(k, key[c]);
    key[i] = k;
  }
  std::vector<uint32_t> order;
  for (uint32_t i = 0; i < els.size(); ++i)
    if (!els[i].leaf()) order.push_back(i);
  std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
    if (key[a] != key[b]) return key[a] < key[b];
    if (els[a].depth != els[b].depth) return els[a].depth > els[b].depth;
    return a < b;
  });
  if (keys_out) {
    keys_out->resize(order.size());
    for (size_t i = 0; i < order.size(); ++i) (*keys_out)[i] = key[order[i]];
  }
  return order;
}

size_t leaf_count(const std::vector<Element>& els) {
  return size_t(std::count_if(els.begin(), els.end(), [](const Element& e) { return e.leaf(); }));
}

size_t collapses_for(size_t leaves, size_t target) {
  if (target >= leaves) return 0;
  return (leaves - target + 2) / 3;
}

size_t collapses_for_threshold(const std::vector<float>& keys, float threshold) {
  return size_t(std::lower_bound(keys.begin(), keys.end(), threshold) - keys.begin());
}

std::vector<uint32_t> displayed_elements(const std::vector<Element>& els, const std::vector<uint32_t>& order,
                                         size_t collapses) {
  std::vector<uint8_t> collapsed(els.size(), 0);
  for (size_t k = 0; k < std::min(collapses, order.size()); ++k) collapsed[order[k]] = 1;
  std::vector<uint32_t> out;
  // Roots first, then children in creation order: parents precede children, so "hidden"
  // propagates in one forward pass.
  std::vector<uint8_t> hidden(els.size(), 0);
  for (uint32_t i = 0; i < els.size(); ++i) {
    const Element& e = els[i];
    if (e.parent != kNone && (hidden[e.parent] || collapsed[e.parent])) hidden[i] = 1;
    if (hidden[i]) continue;
    if (e.leaf() || collapsed[i]) out.push_back(i);
  }
  return out;
}

namespace {
// Corners are dyadic in parametric space: exact integers on a 2^kGrid lattice.
constexpr int kGrid = 24;
struct Key {
  uint32_t polygon;
  int32_t s, t;
  bool operator==(const Key& o) const { return polygon == o.polygon && s == o.s && t == o.t; }
};
struct KeyHash {
  size_t operator()(const Key& k) const {
    uint64_t h =
        uint64_t(k.polygon) * 0x9E3779B97F4A7C15ull ^ (uint64_t(uint32_t(k.s)) << 32 | uint32_t(k.t));
    h ^= h >> 29;
    h *= 0xBF58476D1CE4E5B9ull;
    return size_t(h ^ (h >> 32));
  }
};
Key key_of(uint32_t polygon, glm::vec2 st) {
  const double scale = double(1 << kGrid);
  return Key{polygon, int32_t(std::lround(double(st.x) * scale)), int32_t(std::lround(double(st.y) * scale))};
}
struct Accum {
  glm::vec3 sum{0.0f};
  float weight = 0;
  glm::vec3 value{0.0f};
};
}  // namespace

DisplayedMesh vertex_radiosity(const std::vector<Element>& els, const std::vector<InputPolygon>& polys,
                               const std::vector<uint32_t>& displayed) {
  std::unordered_map<Key, Accum, KeyHash> verts;
  verts.reserve(displayed.size() * 3);
  for (uint32_t i : displayed) {
    const Element& e = els[i];
    const uint32_t nc = polys[e.polygon].vertex_count;
    for (uint32_t k = 0; k < nc; ++k) {
      Accum& a = verts[key_of(e.polygon, e.st[k])];
      a.sum += e.area * e.radiosity;
      a.weight += e.area;
    }
  }
  for (auto& [k, a] : verts) a.value = a.weight > 0 ? a.sum / a.weight : glm::vec3(0.0f);

  // T-vertices, coarse to fine.
  std::vector<uint32_t> by_depth = displayed;
  std::stable_sort(by_depth.begin(), by_depth.end(),
                   [&](uint32_t a, uint32_t b) { return els[a].depth < els[b].depth; });
  uint32_t max_depth = 0;
  for (uint32_t i : displayed) max_depth = std::max(max_depth, els[i].depth);
  for (uint32_t i : by_depth) {
    const Element& e = els[i];
    const uint32_t nc = polys[e.polygon].vertex_count;
    const uint32_t steps = 1u << std::min<uint32_t>(max_depth - e.depth, 20);
    if (steps < 2) continue;
    for (uint32_t k = 0; k < nc; ++k) {
      const glm::vec2 p = e.st[k], q = e.st[(k + 1) % nc];
      const glm::vec3 vp = verts[key_of(e.polygon, p)].value, vq = verts[key_of(e.polygon, q)].value;
      for (uint32_t j = 1; j < steps; ++j) {
        const float t = float(j) / float(steps);
        auto it = verts.find(key_of(e.polygon, p + t * (q - p)));
        if (it != verts.end()) it->second.value = vp + t * (vq - vp);
      }
    }
  }
  DisplayedMesh out;
  out.elements = displayed;
  out.corner_radiosity.resize(displayed.size() * 4, glm::vec3(0.0f));
  for (size_t n = 0; n < displayed.size(); ++n) {
    const Element& e = els[displayed[n]];
    for (uint32_t k = 0; k < polys[e.polygon].vertex_count; ++k)
      out.corner_radiosity[n * 4 + k] = verts[key_of(e.polygon, e.st[k])].value;
  }
  return out;
}

}  // namespace triage::simplify
