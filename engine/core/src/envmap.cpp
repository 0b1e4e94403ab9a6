#include "triage/envmap.h"

#include "triage/assert.h"

#include <algorithm>
#include <cmath>

namespace triage::envmap {

namespace {
constexpr float kPi = 3.14159265358979f;
float area_element(float a, float b) { return std::atan2(a * b, std::sqrt(a * a + b * b + 1.0f)); }
float luminance(const glm::vec3& c) { return perception::luminance(c.r, c.g, c.b); }
}  // namespace

glm::vec3 direction(uint32_t face, float u, float v) {
  const float sc = 2.0f * u - 1.0f, tc = 2.0f * v - 1.0f;
  glm::vec3 d;
  switch (face) {
    case 0: d = {1.0f, -tc, -sc}; break;
    case 1: d = {-1.0f, -tc, sc}; break;
    case 2: d = {sc, 1.0f, tc}; break;
    case 3: d = {sc, -1.0f, -tc}; break;
    case 4: d = {sc, -tc, 1.0f}; break;
    default: d = {-sc, -tc, -1.0f}; break;
  }
  return glm::normalize(d);
}

float texel_solid_angle(uint32_t x, uint32_t y, uint32_t size) {
  const float inv = 2.0f / float(size);
  const float a0 = float(x) * inv - 1.0f, a1 = a0 + inv, b0 = float(y) * inv - 1.0f, b1 = b0 + inv;
  return area_element(a1, b1) - area_element(a0, b1) - area_element(a1, b0) + area_element(a0, b0);
}

CubeMap::CubeMap(uint32_t s, glm::vec3 fill) : size(s) {
  for (auto& f : faces) f.assign(size_t(s) * s, fill);
}

const glm::vec3& CubeMap::lookup(const glm::vec3& d) const {
  const glm::vec3 a = glm::abs(d);
  uint32_t face;
  float sc, tc, ma;
  if (a.x >= a.y && a.x >= a.z) {
    face = d.x >= 0 ? 0 : 1;
    ma = a.x;
    sc = d.x >= 0 ? -d.z : d.z;
    tc = -d.y;
  } else if (a.y >= a.z) {
    face = d.y >= 0 ? 2 : 3;
    ma = a.y;
    sc = d.x;
    tc = d.y >= 0 ? d.z : -d.z;
  } else {
    face = d.z >= 0 ? 4 : 5;
    ma = a.z;
    sc = d.z >= 0 ? d.x : -d.x;
    tc = -d.y;
  }
  const float u = 0.5f * (sc / ma + 1.0f), v = 0.5f * (tc / ma + 1.0f);
  const uint32_t x = std::min(size - 1, uint32_t(std::max(0.0f, u * float(size))));
  const uint32_t y = std::min(size - 1, uint32_t(std::max(0.0f, v * float(size))));
  return faces[face][size_t(y) * size + x];
}

float lobe_integral(float n, const glm::vec3& r, uint32_t size) {
  const glm::vec3 rn = glm::normalize(r);
  double sum = 0;
  for (uint32_t f = 0; f < 6; ++f)
    for (uint32_t y = 0; y < size; ++y)
      for (uint32_t x = 0; x < size; ++x) {
        const float c =
            glm::dot(rn, direction(f, (float(x) + 0.5f) / float(size), (float(y) + 0.5f) / float(size)));
        if (c > 0)
          sum += (n + 1.0) / (2.0 * kPi) * std::pow(double(c), double(n)) * texel_solid_angle(x, y, size);
      }
  return float(sum);
}

CubeMap prefilter_phong(const CubeMap& in, float n, uint32_t out_size) {
  // The input's directions and solid angles once.
  std::vector<glm::vec3> dirs, radiance;
  std::vector<float> dw;
  for (uint32_t f = 0; f < 6; ++f)
    for (uint32_t y = 0; y < in.size; ++y)
      for (uint32_t x = 0; x < in.size; ++x) {
        dirs.push_back(direction(f, (float(x) + 0.5f) / float(in.size), (float(y) + 0.5f) / float(in.size)));
        dw.push_back(texel_solid_angle(x, y, in.size));
        radiance.push_back(in.at(f, x, y));
      }
  CubeMap out(out_size);
  for (uint32_t f = 0; f < 6; ++f)
    for (uint32_t y = 0; y < out_size; ++y)
      for (uint32_t x = 0; x < out_size; ++x) {
        const glm::vec3 r =
            direction(f, (float(x) + 0.5f) / float(out_size), (float(y) + 0.5f) / float(out_size));
        glm::dvec3 acc(0.0);
        double wsum = 0;
        for (size_t i = 0; i < dirs.size(); ++i) {
          const float c = glm::dot(r, dirs[i]);
          if (c <= 0) continue;
          const double w = (n + 1.0) / (2.0 * kPi) * std::pow(double(c), double(n)) * dw[i];
          acc += glm::dvec3(radiance[i]) * w;
          wsum += w;
        }
        out.at(f, x, y) = wsum > 0 ? glm::vec3(acc / wsum) : glm::vec3(0.0f);
      }
  return out;
}

uint32_t face_size_for_lobe(float n, uint32_t min_size, uint32_t max_size) {
  if (!(n > 0)) return min_size;
  const float half = std::acos(std::pow(0.5f, 1.0f / n));  // cos^n α = 1/2
  // A face spans π/2 over `size` texels: two texels across the half-width.
  const float need = kPi / std::max(half, 1e-6f);
  uint32_t s = 1;
  while (float(s) < need && s < max_size) s *= 2;
  return std::clamp(s, min_size, max_size);
}

CubeMap downsample(const CubeMap& in) {
  if (in.size <= 1) return in;
  CubeMap out(in.size / 2);
  for (uint32_t f = 0; f < 6; ++f)
    for (uint32_t y = 0; y < out.size; ++y)
      for (uint32_t x = 0; x < out.size; ++x)
        out.at(f, x, y) = 0.25f * (in.at(f, 2 * x, 2 * y) + in.at(f, 2 * x + 1, 2 * y) +
                                   in.at(f, 2 * x, 2 * y + 1) + in.at(f, 2 * x + 1, 2 * y + 1));
  return out;
}

float mean_luminance(const CubeMap& m) {
  double sum = 0, w = 0;
  for (uint32_t f = 0; f < 6; ++f)
    for (uint32_t y = 0; y < m.size; ++y)
      for (uint32_t x = 0; x < m.size; ++x) {
        const double dw = texel_solid_angle(x, y, m.size);
        sum += luminance(m.at(f, x, y)) * dw;
        w += dw;
      }
  return w > 0 ? float(sum / w) : 0.0f;
}

float spatial_difference(const CubeMap& fine, const CubeMap& coarse) {
  const float mean = mean_luminance(fine);
  if (!(mean > 0)) return 0.0f;
  double sum = 0, w = 0;
  for (uint32_t f = 0; f < 6; ++f)
    for (uint32_t y = 0; y < fine.size; ++y)
      for (uint32_t x = 0; x < fine.size; ++x) {
        const glm::vec3 d =
            direction(f, (float(x) + 0.5f) / float(fine.size), (float(y) + 0.5f) / float(fine.size));
        const double dw = texel_solid_angle(x, y, fine.size);
        sum += std::fabs(luminance(fine.at(f, x, y)) - luminance(coarse.lookup(d))) * dw;
        w += dw;
      }
  return float(sum / w / mean);
}

float spatial_to_coarsest(const CubeMap& fine) { return spatial_to_coarser(fine, fine.size); }

float spatial_to_coarser(const CubeMap& fine, uint32_t factor) {
  const float mean = mean_luminance(fine);
  if (!(mean > 0) || fine.size == 0 || factor <= 1) return 0.0f;
  factor = std::min(factor, fine.size);
  const uint32_t n = fine.size;
  double sum = 0, w = 0;
  for (uint32_t f = 0; f < 6; ++f)
    for (uint32_t by = 0; by < n; by += factor)
      for (uint32_t bx = 0; bx < n; bx += factor) {
        const uint32_t ey = std::min(by + factor, n), ex = std::min(bx + factor, n);
        double block_sum = 0, block_w = 0;
        for (uint32_t y = by; y < ey; ++y)
          for (uint32_t x = bx; x < ex; ++x) {
            const double dw = texel_solid_angle(x, y, n);
            block_sum += luminance(fine.at(f, x, y)) * dw;
            block_w += dw;
          }
        const double block_mean = block_sum / block_w;
        for (uint32_t y = by; y < ey; ++y)
          for (uint32_t x = bx; x < ex; ++x)
            sum += std::fabs(luminance(fine.at(f, x, y)) - block_mean) * texel_solid_angle(x, y, n);
        w += block_w;
      }
  return float(sum / w / mean);
}

void lobe_luminances(const perception::DisplayModel& display, const Shading& s, float* l_d, float* l_s) {
  const float d = std::max(0.0f, s.rd * s.texture_mean * s.light), sp = std::max(0.0f, s.rs * s.env_mean);
  const float total = d + sp;
  const float l = total > 0 ? display.luminance_of_linear(total) : 0.0f;
  *l_d = total > 0 ? l * d / total : 0.0f;
  *l_s = total > 0 ? l * sp / total : 0.0f;
}

float diffuse_factor(const perception::DisplayModel& display, const Shading& s) {
  float ld, ls;
  lobe_luminances(display, s, &ld, &ls);
  return ld > 0 ? ld / perception::tvi(ld + ls) : 0.0f;
}

float diffuse_factor(const perception::DisplayModel& display, const Shading& s, const float* quartiles) {
  if (!quartiles || !(quartiles[3] > 0.0f)) return diffuse_factor(display, s);
  const float d = std::max(0.0f, s.rd * s.texture_mean * s.light), sp = std::max(0.0f, s.rs * s.env_mean);
  if (!(d > 0)) return 0.0f;
  constexpr float kStep = 0.1f;  // the relative change judged: a texture detail's size
  // The display's curve before quantisation is linear up to white (its transfer and the
  // decoding cancel); quantisation only decides whether the change reaches the next code.
  auto shown = [&](float v) { return display.white_luminance * std::min(1.0f, std::max(0.0f, v)); };
  // The clip and the 8-bit codes are judged on the diffuse value alone: the specular lobe's
  // light varies over the surface (its highlight is somewhere, not everywhere), and its mean
  // added to every texel would clip texels that are shown unclipped away from the highlight.
  // The TVI adapts to both lobes (METHOD §3).
  float sum = 0.0f;
  for (uint32_t q = 0; q < 4; ++q) {
    const float r = quartiles[q];
    if (!(r > 1e-4f)) continue;  // black texels: no error shows
    const float dq = r * d;
    const float hi = dq * (1.0f + kStep), lo = dq * (1.0f - kStep);
    if (!(display.luminance_of_linear(hi) > display.luminance_of_linear(lo))) continue;  // one code
    const float l = display.white_luminance * (dq + sp);
    if (!(l > 0.0f)) continue;
    sum += (shown(hi) - shown(lo)) / (2.0f * kStep) / perception::tvi(l);
  }
  return 0.25f * sum;
}

float envmap_error(const perception::DisplayModel& display, const Shading& s, float spatial,
                   float elevation_mean) {
  float ld, ls;
  lobe_luminances(display, s, &ld, &ls);
  if (!(ls > 0)) return 0.0f;
  return ls / perception::tvi(ld + ls) * spatial / std::max(1.0f, elevation_mean);
}

Error choose_maps(ResourceAllocator& allocator, const perception::DisplayModel& display, const Candidate* c,
                  uint32_t count, uint32_t slots, uint32_t* choice, AllocationResult* result, float pooling) {
  if (count && (!c || !choice)) return Error::InvalidArgument;
  if (!(pooling >= 1.0f && pooling <= 16.0f)) return Error::InvalidArgument;
  if (Error e = allocator.begin(count); e != Error::Ok) return e;
  for (uint32_t i = 0; i < count; ++i) {
    const uint64_t cost[2] = {1, 0};
    const float err = envmap_error(display, c[i].shading, c[i].spatial, c[i].elevation_mean);
    const float q[2] = {0.0f, map_quality(c[i].coverage, err, pooling)};
    if (Error e = allocator.set_action(i, 0, 2, cost, q); e != Error::Ok) return e;
  }
  return allocator.decide(slots, nullptr, choice, result);
}

Error cap_slots(ResourceAllocator& allocator, uint64_t budget, const SlotActions& m, uint32_t cap,
                uint32_t* pick, uint32_t* scratch_pick, float* scratch_q, AllocationResult* result,
                Error* status, double* cap_loss) {
  *cap_loss = 0;
  const uint32_t a0 = m.first_action;
  auto held = [&](uint32_t k) { return pick[a0 + k] + 1u < m.n[k]; };
  auto held_count = [&] {
    uint32_t c = 0;
    for (uint32_t k = 0; k < m.count; ++k) c += held(k) ? 1 : 0;
    return c;
  };
  // The held map whose release costs least, narrowed to its last approximation; its loss.
  auto narrow_least_held = [&]() -> float {
    uint32_t drop = ~0u;
    float least = 0;
    for (uint32_t k = 0; k < m.count; ++k) {
      if (!held(k)) continue;
      const float* q = m.q + size_t(k) * m.stride;
      const float loss = q[pick[a0 + k]] - q[m.n[k] - 1u];
      if (drop == ~0u || loss < least) {
        drop = k;
        least = loss;
      }
    }
    TRIAGE_ASSERT(drop != ~0u, "narrowed with no map held");
    const uint32_t last = m.n[drop] - 1u;
    // (cannot fail: the same action's arrays, a narrower range)
    (void)allocator.set_action(a0 + drop, last, m.n[drop], m.cost + size_t(drop) * m.stride,
                               m.q + size_t(drop) * m.stride);
    pick[a0 + drop] = last;
    return std::max(least, 0.0f);
  };
  uint32_t count = held_count();
  if (count <= cap || (*status != Error::Ok && *status != Error::BudgetExceeded)) return Error::Ok;
  AllocationResult& r = *result;
  const double bound = r.quality + r.gap_bound;
  for (uint32_t round = 0; round < m.count && count > cap; ++round) {
    for (; count > cap; --count) *cap_loss += double(narrow_least_held());
    *status = allocator.decide(budget, pick, pick, &r);  // the freed bytes spent again
    count = held_count();
  }
  float lambda[2] = {0, 0};
  bool have[2] = {false, false};
  for (uint32_t k = 0; k < m.count; ++k) {
    const float* q = m.q + size_t(k) * m.stride;
    const float full = q[m.first[k]] - q[m.n[k] - 1u];  // what holding its best saves
    const uint32_t i = held(k) ? 0 : 1;
    if (i == 1 && !(full > 0)) continue;
    if (!have[i] || (i == 0 ? full < lambda[0] : full > lambda[1])) {
      lambda[i] = full;
      have[i] = true;
    }
  }
  double best = bound;
  for (uint32_t i = 0; i < 2; ++i) {
    if (!have[i]) continue;
    for (uint32_t k = 0; k < m.count; ++k) {
      const uint32_t n = m.n[k];
      for (uint32_t a = 0; a < n; ++a)
        scratch_q[a] = m.q[size_t(k) * m.stride + a] - (a + 1u < n ? lambda[i] : 0.0f);
      if (Error se = allocator.set_action(a0 + k, m.first[k], n, m.cost + size_t(k) * m.stride, scratch_q);
          se != Error::Ok)
        return se;
    }
    AllocationResult rl;
    const Error le = allocator.decide(budget, pick, scratch_pick, &rl);
    if (le == Error::Ok || le == Error::BudgetExceeded)
      best = std::min(best, double(lambda[i]) * double(cap) + rl.quality + rl.gap_bound);
  }
  r.gap_bound = std::max(0.0, best - r.quality);
  return Error::Ok;
}

}  // namespace triage::envmap
