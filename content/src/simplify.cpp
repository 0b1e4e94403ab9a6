#include "triage/content/simplify.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace triage::content::simplify {

using mesh::luma;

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
  std::vector<float> lum(els.size());
  for (size_t i = 0; i < els.size(); ++i) lum[i] = l_of(els[i], &in);
  std::vector<float> c(els.size(), 0.0f);
  std::vector<uint32_t> stack;
  for (size_t i = 0; i < els.size(); ++i) {
    const Element& n = els[i];
    if (n.leaf()) continue;
    const float l = lum[i];
    float d = 0;
    if (in.leaf_error) {
      // Σ A_l |L_l − L_I| / Σ A_l over the leaves below (each leaf is visited once per
      // ancestor: depth × leaves in all).
      double sum = 0, area = 0;
      stack.assign(1, uint32_t(i));
      while (!stack.empty()) {
        const uint32_t k = stack.back();
        stack.pop_back();
        if (els[k].leaf()) {
          sum += double(els[k].area) * std::fabs(lum[k] - l);
          area += double(els[k].area);
        } else {
          for (uint32_t q = els[k].first_child; q < els[k].first_child + 4; ++q) stack.push_back(q);
        }
      }
      d = area > 0 ? float(sum / area) : 0.0f;
    } else {
      d = child_mad(els, n, l, &l_of, &in);
    }
    const float elev = in.elevation ? std::max(1.0f, in.elevation(n.polygon, n)) : 1.0f;
    float v = d / (perception::tvi(l) * elev);
    if (in.pooling_beta != 1.0f) v = std::pow(v, in.pooling_beta);
    c[i] = v * (in.area_weighted ? n.area : 1.0f);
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

size_t collapses_for_threshold(const std::vector<float>& keys, float threshold) {
  return size_t(std::lower_bound(keys.begin(), keys.end(), threshold) - keys.begin());
}

}  // namespace triage::content::simplify
