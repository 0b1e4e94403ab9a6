#include "triage/content/radiosity.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "ray_scene.h"
#include "triage/assert.h"

namespace triage::content::radiosity {

using glm::vec2;
using glm::vec3;

namespace {
constexpr float kPi = 3.14159265358979f;
}

namespace {

float tri_area(const vec3& a, const vec3& b, const vec3& c) {
  return 0.5f * glm::length(glm::cross(b - a, c - a));
}

float element_area(const InputPolygon& poly, const vec2* st) {
  if (poly.vertex_count == 3) {
    return tri_area(polygon_point(poly, st[0]), polygon_point(poly, st[1]), polygon_point(poly, st[2]));
  }
  const vec3 a = polygon_point(poly, st[0]), b = polygon_point(poly, st[1]);
  const vec3 c = polygon_point(poly, st[2]), d = polygon_point(poly, st[3]);
  return tri_area(a, b, c) + tri_area(a, c, d);
}

vec2 element_centre_st(const InputPolygon& poly, const Element& e) {
  if (poly.vertex_count == 3) return (e.st[0] + e.st[1] + e.st[2]) / 3.0f;
  return 0.25f * (e.st[0] + e.st[1] + e.st[2] + e.st[3]);
}

// Sample points of an element: n x n stratified in its parameter range (quads); for
// triangles the 4 child centroids when n > 1, else the centroid.
uint32_t sample_points(const InputPolygon& poly, const Element& e, uint32_t n, vec3* out) {
  if (poly.vertex_count == 3) {
    if (n <= 1) {
      out[0] = polygon_point(poly, element_centre_st(poly, e));
      return 1;
    }
    const vec2 a = e.st[0], b = e.st[1], c = e.st[2];
    const vec2 ab = 0.5f * (a + b), bc = 0.5f * (b + c), ca = 0.5f * (c + a);
    const vec2 tris[4][3] = {{a, ab, ca}, {ab, b, bc}, {ca, bc, c}, {ab, bc, ca}};
    for (int i = 0; i < 4; ++i) out[i] = polygon_point(poly, (tris[i][0] + tris[i][1] + tris[i][2]) / 3.0f);
    return 4;
  }
  uint32_t k = 0;
  for (uint32_t j = 0; j < n; ++j)
    for (uint32_t i = 0; i < n; ++i) {
      const float u = (float(i) + 0.5f) / float(n), v = (float(j) + 0.5f) / float(n);
      // Bilinear in the element's own parametric corners.
      const vec2 st =
          (1 - u) * (1 - v) * e.st[0] + u * (1 - v) * e.st[1] + u * v * e.st[2] + (1 - u) * v * e.st[3];
      out[k++] = polygon_point(poly, st);
    }
  return k;
}

float point_polygon(const vec3& x, const vec3& n, const vec3* q, uint32_t count);
float mean_point_ff(const vec3* sa, uint32_t ka, const vec3& na, const vec3* cb, uint32_t kb, const vec3& nb,
                    const vec3& cb_centre, float* lo, float* hi);
uint32_t element_corners(const InputPolygon& poly, const Element& e, vec3* out);
// form_factor() with the two polygons' unit normals given (the solver keeps them).
float form_factor_n(const Scene& scene, const Element& a, const Element& b, const vec3& na, const vec3& nb,
                    uint32_t samples, float* spread);

// ---- The solver -------------------------------------------------------------------------
class Solver {
 public:
  Solver(const Scene& scene, const Params& params) : scene_(scene), p_(params), rays_(scene) {
    normals_.reserve(scene.polygons.size());
    float total_area = 0, power = 0;
    for (const InputPolygon& poly : scene.polygons) {
      normals_.push_back(polygon_normal(poly));
      const float a = polygon_area(poly);
      total_area += a;
      power += luma(poly.emission) * a;
    }
    min_area_ = p_.min_area * total_area;
    vec3 lo(1e30f), hi(-1e30f), rlo(1e30f), rhi(-1e30f);
    for (const InputPolygon& poly : scene.polygons) {
      const bool emits = luma(poly.emission) > 0.0f;
      emitter_.push_back(emits ? 1 : 0);
      for (uint32_t k = 0; k < poly.vertex_count; ++k) {
        lo = glm::min(lo, poly.p[k]);
        hi = glm::max(hi, poly.p[k]);
        if (poly.occludes) {
          rlo = glm::min(rlo, poly.p[k]);
          rhi = glm::max(rhi, poly.p[k]);
        }
      }
    }
    // Rays start 1e-5 of the solid scene's size off their polygon and reach past everything.
    const float size = rlo.x <= rhi.x ? std::max(glm::length(rhi - rlo), 1e-6f) : 1.0f;
    ray_eps_ = 1e-5f * size;
    ray_max_ = 2.0f * std::max(size, lo.x <= hi.x ? glm::length(hi - lo) : 1.0f);
    // [ours] The power that scales the refinement threshold counts, of each emitter, only the
    // share that can reach the bounding sphere of the scene's solid polygons (all but the
    // non-occluding sun and sky): (r/d)² for an emitter at distance d > r from its centre. A
    // far sun sends nearly all its power past the scene; counted whole, it would make every
    // threshold too coarse. Lamps are solid and inside the sphere: they count whole.
    if (rlo.x <= rhi.x) {
      const vec3 centre = 0.5f * (rlo + rhi);
      const float r = std::max(0.5f * glm::length(rhi - rlo), 1e-6f);
      power = 0;
      for (const InputPolygon& poly : scene.polygons) {
        vec3 c(0.0f);
        for (uint32_t k = 0; k < poly.vertex_count; ++k) c += poly.p[k] / float(poly.vertex_count);
        const float d = glm::length(c - centre);
        power += luma(poly.emission) * polygon_area(poly) * (d > r ? (r / d) * (r / d) : 1.0f);
      }
    }
    eps_ = p_.bf_epsilon * std::max(power, 1e-12f);
  }

  Solution run() {
    if (!rays_.error().empty()) {
      Solution failed;
      failed.error = rays_.error();
      return failed;
    }
    // Roots: one element per input polygon.
    for (uint32_t i = 0; i < scene_.polygons.size(); ++i) {
      const InputPolygon& poly = scene_.polygons[i];
      Element e;
      e.polygon = i;
      if (poly.vertex_count == 3) {
        e.st[0] = {0, 0};
        e.st[1] = {1, 0};
        e.st[2] = {0, 1};
      } else {
        e.st[0] = {0, 0};
        e.st[1] = {1, 0};
        e.st[2] = {1, 1};
        e.st[3] = {0, 1};
      }
      finish_element(e);
      e.radiosity = poly.emission;
      elements_.push_back(e);
    }
    // Initial linking: every pair of polygons that face each other (or, for large scenes,
    // the pairs the rays find), refined.
    std::vector<Candidate> work;
    const uint32_t n = uint32_t(scene_.polygons.size());
    Solution out;
    if (p_.linking == Linking::Rays) {
      out.link_rays_cast = ray_links(work, links_);
    } else {
      for (uint32_t i = 0; i < n; ++i)
        for (uint32_t j = i + 1; j < n; ++j)
          if (facing(elements_[i], elements_[j])) work.push_back({i, j});
    }
    refine(std::move(work), links_);
    for (uint32_t pass = 0; pass < std::max(1u, p_.refine_passes); ++pass) {
      if (pass > 0) {
        // With the new radiosities, links whose error is now too large are refined again.
        std::vector<Interaction> next;
        std::vector<Candidate> redo;
        next.reserve(links_.size());
        for (const Interaction& l : links_) {
          if (split_choice(l) != kNone) {
            redo.push_back({l.a, l.b});
          } else {
            next.push_back(l);
          }
        }
        if (redo.empty()) break;  // nothing left to refine: the hierarchy has converged
        refine(std::move(redo), next);
        links_ = std::move(next);
      }
      solve(pass, out);
      out.passes = pass + 1;
    }
    out.elements = elements_;
    out.root_count = n;
    out.link_count = links_.size();
    out.sampled_links =
        size_t(std::count_if(links_.begin(), links_.end(), [](const Interaction& l) { return l.sampled; }));
    out.leaf_count =
        size_t(std::count_if(elements_.begin(), elements_.end(), [](const Element& e) { return e.leaf(); }));
    out.irradiance = h_total_;
    out.links = links_;
    return out;
  }

 private:
  void finish_element(Element& e) const {
    const InputPolygon& poly = scene_.polygons[e.polygon];
    e.area = element_area(poly, e.st);
    e.centre = polygon_point(poly, element_centre_st(poly, e));
  }

  struct Candidate {
    uint32_t a, b;
  };

  static uint64_t mix64(uint64_t x) {  // splitmix64's finaliser
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
  }
  static float radical_inverse(uint32_t i, uint32_t base) {
    float inv = 1.0f / float(base), f = inv, r = 0.0f;
    for (; i; i /= base, f *= inv) r += f * float(i % base);
    return r;
  }

  // The polygons hit by `link_rays` cosine-distributed rays from polygon i (kNone for a miss,
  // a back face or an emitter), into hits[0..R). A Hammersley/Halton set in four dimensions
  // (position on the polygon, direction), rotated per polygon by the seed.
  void cast_links(uint32_t i, uint32_t* hits) const {
    const InputPolygon& poly = scene_.polygons[i];
    const vec3 n = normals_[i];
    const vec3 helper = std::fabs(n.x) < 0.9f ? vec3(1, 0, 0) : vec3(0, 1, 0);
    const vec3 tu = glm::normalize(glm::cross(helper, n)), tv = glm::cross(n, tu);
    const uint64_t h = mix64(uint64_t(p_.seed) * 0x100000001B3ull + i);
    const float rot[4] = {float(h & 0xFFFF) / 65536.0f, float((h >> 16) & 0xFFFF) / 65536.0f,
                          float((h >> 32) & 0xFFFF) / 65536.0f, float((h >> 48) & 0xFFFF) / 65536.0f};
    const uint32_t R = p_.link_rays;
    for (uint32_t r = 0; r < R; ++r) {
      float u[4] = {(float(r) + 0.5f) / float(R), radical_inverse(r, 2), radical_inverse(r, 3),
                    radical_inverse(r, 5)};
      for (int k = 0; k < 4; ++k) u[k] = u[k] + rot[k] >= 1.0f ? u[k] + rot[k] - 1.0f : u[k] + rot[k];
      vec2 st(u[0], u[1]);
      if (poly.vertex_count == 3 && st.x + st.y > 1.0f) st = vec2(1.0f) - st;
      const float radius = std::sqrt(u[2]), phi = 2.0f * kPi * u[3];
      const vec3 d = glm::normalize(radius * std::cos(phi) * tu + radius * std::sin(phi) * tv +
                                    std::sqrt(std::max(0.0f, 1.0f - u[2])) * n);
      bool front = false;
      const uint32_t j = rays_.nearest(polygon_point(poly, st), d, ray_eps_, ray_max_, i, &front);
      hits[r] = (j == kNone || !front || emitter_[j]) ? kNone : j;
    }
  }

  // Linking::Rays: Monte Carlo links into `links`, the pairs to evaluate exactly into `work`.
  // Returns the number of rays cast.
  uint64_t ray_links(std::vector<Candidate>& work, std::vector<Interaction>& links) {
    const uint32_t n = uint32_t(scene_.polygons.size());
    const uint32_t R = std::max(1u, p_.link_rays);
    p_.link_rays = R;
    struct Count {
      uint32_t lo, hi;      // polygons, lo < hi
      uint32_t c_lo, c_hi;  // rays from lo that hit hi, from hi that hit lo
    };
    std::vector<Count> counts;
    std::vector<uint32_t> hits;
    const uint32_t batch = 1024;
    for (uint32_t first = 0; first < n; first += batch) {
      const uint32_t count = std::min(batch, n - first);
      hits.assign(size_t(count) * R, kNone);
      struct Ctx {
        const Solver* s;
        uint32_t first, rays;
        uint32_t* hits;
      } ctx{this, first, R, hits.data()};
      p_.parallel(
          count,
          [](void* c, size_t begin, size_t end) {
            auto* x = static_cast<Ctx*>(c);
            for (size_t k = begin; k < end; ++k)
              if (!x->s->emitter_[x->first + k])
                x->s->cast_links(x->first + uint32_t(k), x->hits + k * x->rays);
          },
          &ctx);
      for (uint32_t k = 0; k < count; ++k) {
        uint32_t* h = hits.data() + size_t(k) * R;
        std::sort(h, h + R);
        const uint32_t i = first + k;
        for (uint32_t r = 0; r < R && h[r] != kNone;) {
          uint32_t e = r;
          while (e < R && h[e] == h[r]) ++e;
          const uint32_t j = h[r];
          counts.push_back(i < j ? Count{i, j, e - r, 0} : Count{j, i, 0, e - r});
          r = e;
        }
      }
      if (p_.progress) {
        Progress pr;
        pr.stage = "linking";
        pr.fraction = float(first + count) / float(n);
        pr.links = counts.size();
        pr.elements = n;
        p_.progress(pr, p_.progress_user);
      }
    }
    std::sort(counts.begin(), counts.end(),
              [](const Count& a, const Count& b) { return a.lo != b.lo ? a.lo < b.lo : a.hi < b.hi; });
    // Which found pairs are evaluated exactly is decided by their unoccluded form factor
    // from the centres (the contour integral), not by their ray counts: a choice by count
    // would keep the low draws as Monte Carlo links and replace the high ones by their true
    // value, a bias towards too little light. A pair expected to take `exact_link_rays` of
    // R rays is found all but surely (a miss has probability about e^-exact_link_rays).
    const float exact = std::max(1.0f, p_.exact_link_rays) / float(R);
    auto centre_ff = [&](uint32_t from, uint32_t to) {
      const InputPolygon& q = scene_.polygons[to];
      return point_polygon(elements_[from].centre, normals_[from], q.p, q.vertex_count);
    };
    for (size_t k = 0; k < counts.size();) {
      Count c = counts[k];
      size_t e = k + 1;
      for (; e < counts.size() && counts[e].lo == c.lo && counts[e].hi == c.hi; ++e) {
        c.c_lo += counts[e].c_lo;
        c.c_hi += counts[e].c_hi;
      }
      k = e;
      if (facing(elements_[c.lo], elements_[c.hi]) &&
          std::max(centre_ff(c.lo, c.hi), centre_ff(c.hi, c.lo)) >= exact) {
        work.push_back({c.lo, c.hi});
        continue;
      }
      Interaction l;
      l.a = c.lo;
      l.b = c.hi;
      l.f_ab = float(c.c_lo) / float(R);
      l.f_ba = float(c.c_hi) / float(R);
      l.visibility = 1.0f;
      l.sampled = true;
      links.push_back(l);
    }
    // Emitters: every polygon they face, evaluated exactly.
    for (uint32_t i = 0; i < n; ++i) {
      if (!emitter_[i]) continue;
      for (uint32_t j = 0; j < n; ++j)
        if (j != i && (!emitter_[j] || j > i) && facing(elements_[i], elements_[j])) work.push_back({i, j});
    }
    return uint64_t(std::count(emitter_.begin(), emitter_.end(), uint8_t(0))) * R;
  }

  // Any corner of each in front of the other's plane.
  bool facing(const Element& a, const Element& b) const {
    auto in_front = [&](const Element& x, const Element& of) {
      const InputPolygon& px = scene_.polygons[x.polygon];
      const vec3& n = normals_[of.polygon];
      const vec3 o = of.centre;
      for (uint32_t k = 0; k < px.vertex_count; ++k)
        if (glm::dot(polygon_point(px, x.st[k]) - o, n) > 1e-6f) return true;
      return false;
    };
    return a.polygon != b.polygon && in_front(b, a) && in_front(a, b);
  }

  // The element a link should split to reduce its error, or kNone when the link is good.
  uint32_t split_choice(const Interaction& l) const {
    const Element& a = elements_[l.a];
    const Element& b = elements_[l.b];
    const float partial = 2.0f * std::min(l.visibility, 1.0f - l.visibility);
    const float err_a = a.area * luma(b.radiosity) * (l.spread_ab + l.f_ab * partial);
    const float err_b = b.area * luma(a.radiosity) * (l.spread_ba + l.f_ba * partial);
    // Of the sides whose error is too large, split the larger element (Hanrahan et al.):
    // splitting only the side with the larger error would spread a receiver's error over
    // ever more small links, each under the threshold, while their sum stays large.
    const bool want_a = err_a > eps_ && a.area > min_area_;
    const bool want_b = err_b > eps_ && b.area > min_area_;
    if (!want_a && !want_b) return kNone;
    if (want_a && want_b) return a.area >= b.area ? l.a : l.b;
    return want_a ? l.a : l.b;
  }
  void split(uint32_t ie) {
    if (!elements_[ie].leaf()) return;
    const Element parent = elements_[ie];
    const InputPolygon& poly = scene_.polygons[parent.polygon];
    Element kids[4];
    if (poly.vertex_count == 3) {
      const vec2 a = parent.st[0], b = parent.st[1], c = parent.st[2];
      const vec2 ab = 0.5f * (a + b), bc = 0.5f * (b + c), ca = 0.5f * (c + a);
      const vec2 tris[4][3] = {{a, ab, ca}, {ab, b, bc}, {ca, bc, c}, {ab, bc, ca}};
      for (int i = 0; i < 4; ++i)
        for (int k = 0; k < 3; ++k) kids[i].st[k] = tris[i][k];
    } else {
      const vec2* c = parent.st;
      const vec2 m01 = 0.5f * (c[0] + c[1]), m12 = 0.5f * (c[1] + c[2]);
      const vec2 m23 = 0.5f * (c[2] + c[3]), m30 = 0.5f * (c[3] + c[0]);
      const vec2 mid = 0.25f * (c[0] + c[1] + c[2] + c[3]);
      const vec2 q[4][4] = {
          {c[0], m01, mid, m30}, {m01, c[1], m12, mid}, {mid, m12, c[2], m23}, {m30, mid, m23, c[3]}};
      for (int i = 0; i < 4; ++i)
        for (int k = 0; k < 4; ++k) kids[i].st[k] = q[i][k];
    }
    const uint32_t first = uint32_t(elements_.size());
    for (Element& k : kids) {
      k.polygon = parent.polygon;
      k.parent = ie;
      k.depth = parent.depth + 1;
      k.radiosity = parent.radiosity;  // until the next solve
      finish_element(k);
      elements_.push_back(k);
    }
    elements_[ie].first_child = first;
  }

  // Level-synchronous refinement: every round evaluates its candidate pairs in parallel
  // (form factors both ways, their spread, visibility: the expensive part, read-only), then
  // decides serially, splitting elements and queueing the children's pairs for the next round.
  void refine(std::vector<Candidate> work, std::vector<Interaction>& out) {
    std::vector<Interaction> evals;
    std::vector<Candidate> next;
    while (!work.empty()) {
      evals.resize(work.size());
      struct Ctx {
        Solver* s;
        const std::vector<Candidate>* work;
        std::vector<Interaction>* evals;
      } ctx{this, &work, &evals};
      p_.parallel(
          work.size(),
          [](void* c, size_t begin, size_t end) {
            auto* x = static_cast<Ctx*>(c);
            for (size_t i = begin; i < end; ++i)
              (*x->evals)[i] = x->s->evaluate((*x->work)[i].a, (*x->work)[i].b);
          },
          &ctx);
      next.clear();
      for (const Interaction& l : evals) {
        const uint32_t big = split_choice(l);
        if (big == kNone) {
          out.push_back(l);
          continue;
        }
        const uint32_t other = big == l.a ? l.b : l.a;
        split(big);
        const uint32_t first = elements_[big].first_child;
        for (uint32_t c = first; c < first + 4; ++c)
          if (facing(elements_[c], elements_[other])) next.push_back({c, other});
      }
      std::swap(work, next);
      if (p_.progress) {
        Progress pr;
        pr.stage = "refining";
        pr.links = out.size() + work.size();
        pr.elements = elements_.size();
        p_.progress(pr, p_.progress_user);
      }
    }
  }

  Interaction evaluate(uint32_t ia, uint32_t ib) const {
    Interaction l;
    l.a = ia;
    l.b = ib;
    const Element& a = elements_[ia];
    const Element& b = elements_[ib];
    const vec3 &na = normals_[a.polygon], &nb = normals_[b.polygon];
    l.f_ab = form_factor_n(scene_, a, b, na, nb, p_.form_factor_samples, &l.spread_ab);
    l.f_ba = form_factor_n(scene_, b, a, nb, na, p_.form_factor_samples, &l.spread_ba);
    l.visibility = visibility(a, b);
    return l;
  }

  float visibility(const Element& a, const Element& b) const {
    vec3 pa[4], pb[4];
    const InputPolygon& qa = scene_.polygons[a.polygon];
    const InputPolygon& qb = scene_.polygons[b.polygon];
    const uint32_t na = sample_points(qa, a, 2, pa), nb = sample_points(qb, b, 2, pb);
    const uint32_t n = std::min(na, nb);
    uint32_t clear = 0;
    for (uint32_t i = 0; i < n; ++i)
      if (!rays_.occluded(pa[i], pb[(i + 1) % nb], a.polygon, b.polygon)) ++clear;
    return float(clear) / float(n);
  }

  void solve(uint32_t pass, Solution& out) {
    const size_t ne = elements_.size();
    // Directed links per receiver (CSR): a <- b with F_ab vis, b <- a with F_ba vis.
    std::vector<uint32_t> count(ne + 1, 0);
    for (const Interaction& l : links_) {
      ++count[l.a + 1];
      ++count[l.b + 1];
    }
    std::partial_sum(count.begin(), count.end(), count.begin());
    src_.assign(count.back(), 0);
    weight_.assign(count.back(), 0.0f);
    vis_.assign(count.back(), 0.0f);
    offset_ = count;
    std::vector<uint32_t> fill(offset_.begin(), offset_.end() - 1);
    for (const Interaction& l : links_) {
      // A Monte Carlo link's visibility is inside its form factors: -1 marks it for the
      // closure, which has no exact form factor to compare it with.
      const float vis = l.sampled ? -1.0f : l.visibility;
      src_[fill[l.a]] = l.b;
      vis_[fill[l.a]] = vis;
      weight_[fill[l.a]++] = l.f_ab * l.visibility;
      src_[fill[l.b]] = l.a;
      vis_[fill[l.b]] = vis;
      weight_[fill[l.b]++] = l.f_ba * l.visibility;
    }
    compute_closure();
    h_link_.assign(ne, vec3(0.0f));
    h_total_.assign(ne, vec3(0.0f));
    b_new_.assign(ne, vec3(0.0f));
    for (uint32_t it = 0; it < p_.max_iterations; ++it) {
      // Gather (Jacobi: every receiver reads last iteration's B).
      p_.parallel(
          ne,
          [](void* c, size_t begin, size_t end) {
            auto* s = static_cast<Solver*>(c);
            for (size_t e = begin; e < end; ++e) {
              vec3 h(0.0f);
              for (uint32_t k = s->offset_[e]; k < s->offset_[e + 1]; ++k)
                h += s->weight_[k] * s->elements_[s->src_[k]].radiosity;
              s->h_link_[e] = h;
            }
          },
          this);
      // Push irradiance down, pull radiosity up, one polygon per task.
      p_.parallel(
          scene_.polygons.size(),
          [](void* c, size_t begin, size_t end) {
            auto* s = static_cast<Solver*>(c);
            for (size_t r = begin; r < end; ++r) s->push_pull(uint32_t(r), vec3(0.0f));
          },
          this);
      // The residual is relative to the largest reflected radiosity (B - E): an emitter far
      // brighter than anything it lights (the sun) must not make every change look small.
      float max_b = 0, max_d = 0;
      for (size_t e = 0; e < ne; ++e) {
        max_b = std::max(max_b, luma(b_new_[e] - scene_.polygons[elements_[e].polygon].emission));
        max_d = std::max(max_d, std::fabs(luma(b_new_[e]) - luma(elements_[e].radiosity)));
        elements_[e].radiosity = b_new_[e];
      }
      out.residual = max_b > 0 ? max_d / max_b : 0.0f;
      ++out.iterations;
      if (p_.progress) {
        Progress pr;
        pr.pass = pass;
        pr.iteration = it;
        pr.links = links_.size();
        pr.elements = size_t(
            std::count_if(elements_.begin(), elements_.end(), [](const Element& e) { return e.leaf(); }));
        pr.residual = out.residual;
        p_.progress(pr, p_.progress_user);
      }
      if (out.residual < p_.tolerance) break;
    }
  }

  // [ours] Closure correction. A link at an ancestor applies the ancestor's mean form factor
  // to every leaf below it, so a leaf near an edge can receive from its links' sources a
  // total form factor well off what it really sees (it is the mean over the ancestor that is
  // right). Per leaf we measure both sums over the links on its path, the links' values and
  // the leaf's own (same sampling, same visibility), and scale the leaf's gathered
  // irradiance by their ratio. In a closed box every leaf then sees exactly its hemisphere,
  // so the white furnace and the energy balance hold per element, not just on average.
  //
  // Per leaf, own = Σ over the path of the links' weights where the leaf's value is the link's
  // (its own links, Monte Carlo links) + E, the leaf's own form factors times visibility to
  // the sources of its ancestors' exact links. E is what costs (a large root's leaves each
  // see its thousands of links), and a later pass changes few links: each leaf keeps E from
  // the previous pass and adds or takes away the terms of the exact links its ancestors
  // gained or lost since (the lists' differences, found once per element). A leaf made in
  // this pass computes E in full.
  struct Exact {
    uint32_t src;
    float vis;
    bool operator<(const Exact& o) const { return src != o.src ? src < o.src : vis < o.vis; }
  };
  void compute_closure() {
    const size_t ne = elements_.size();
    // Each element's exact links (sorted), its links' weight sum and the Monte Carlo part.
    std::vector<uint32_t> ex_offset(ne + 1, 0);
    std::vector<Exact> ex;
    all_w_.assign(ne, 0.0);
    mc_w_.assign(ne, 0.0);
    for (size_t x = 0; x < ne; ++x) {
      for (uint32_t k = offset_[x]; k < offset_[x + 1]; ++k) {
        all_w_[x] += weight_[k];
        if (vis_[k] < 0.0f)
          mc_w_[x] += weight_[k];
        else
          ex.push_back({src_[k], vis_[k]});
      }
      ex_offset[x + 1] = uint32_t(ex.size());
      std::sort(ex.begin() + ex_offset[x], ex.end());
    }
    // What each element of the previous pass gained (+) and lost (−).
    const size_t prev_ne = prev_ex_offset_.empty() ? 0 : prev_ex_offset_.size() - 1;
    std::vector<uint32_t> d_offset(ne + 1, 0);
    std::vector<Exact> d;
    std::vector<int8_t> d_sign;
    for (size_t x = 0; x < ne; ++x) {
      if (x < prev_ne) {
        const Exact *o = prev_ex_.data() + prev_ex_offset_[x], *oe = prev_ex_.data() + prev_ex_offset_[x + 1];
        const Exact *n = ex.data() + ex_offset[x], *nn = ex.data() + ex_offset[x + 1];
        while (o != oe || n != nn) {
          if (n == nn || (o != oe && *o < *n)) {
            d.push_back(*o++);
            d_sign.push_back(-1);
          } else if (o == oe || *n < *o) {
            d.push_back(*n++);
            d_sign.push_back(1);
          } else {
            ++o;
            ++n;
          }
        }
      }
      d_offset[x + 1] = uint32_t(d.size());
    }
    // The corners of the elements made since the last pass (an element never moves).
    const size_t had = corners_.size() / 4;
    corners_.resize(4 * ne);
    for (size_t x = had; x < ne; ++x)
      element_corners(scene_.polygons[elements_[x].polygon], elements_[x], &corners_[4 * x]);
    closure_.resize(ne, 1.0f);
    own_ff_.resize(ne, 0.0);
    // Leaves from here on compute their sum in full (made since the last pass).
    const size_t fresh_from = p_.closure_from_scratch ? 0 : prev_ne;
    struct Ctx {
      Solver* s;
      size_t fresh_from;
      const uint32_t *ex_offset, *d_offset;
      const Exact *ex, *d;
      const int8_t* d_sign;
    } ctx{this, fresh_from, ex_offset.data(), d_offset.data(), ex.data(), d.data(), d_sign.data()};
    p_.parallel(
        ne,
        [](void* c, size_t begin, size_t end) {
          const auto* x = static_cast<const Ctx*>(c);
          Solver* s = x->s;
          for (size_t e = begin; e < end; ++e) {
            const Element& leaf = s->elements_[e];
            if (!leaf.leaf() || leaf.parent == kNone) continue;  // a root's own links are its own
            // form_factor(leaf, src) on the leaf's sample points and the sources' corners,
            // each computed once.
            vec3 sa[16];
            const uint32_t ka = sample_points(s->scene_.polygons[leaf.polygon], leaf,
                                              std::clamp(s->p_.form_factor_samples, 1u, 4u), sa);
            const vec3& na = s->normals_[leaf.polygon];
            const auto ff = [&](uint32_t src) {
              const Element& b = s->elements_[src];
              float lo = 1e30f, hi = 0;
              return double(mean_point_ff(sa, ka, na, &s->corners_[4 * size_t(src)],
                                          s->scene_.polygons[b.polygon].vertex_count, s->normals_[b.polygon],
                                          b.centre, &lo, &hi));
            };
            const bool fresh = e >= x->fresh_from;
            double e_ff = fresh ? 0.0 : s->own_ff_[e];
            double own = s->all_w_[e], linked = s->all_w_[e];
            for (uint32_t a = leaf.parent; a != kNone; a = s->elements_[a].parent) {
              own += s->mc_w_[a];
              linked += s->all_w_[a];
              if (fresh) {
                for (uint32_t k = x->ex_offset[a]; k < x->ex_offset[a + 1]; ++k)
                  e_ff += ff(x->ex[k].src) * x->ex[k].vis;
              } else {
                for (uint32_t k = x->d_offset[a]; k < x->d_offset[a + 1]; ++k)
                  e_ff += double(x->d_sign[k]) * ff(x->d[k].src) * x->d[k].vis;
              }
            }
            s->own_ff_[e] = e_ff;
            own += e_ff;
            s->closure_[e] = linked > 1e-12 ? float(own / linked) : 1.0f;
          }
        },
        &ctx);
    prev_ex_offset_ = std::move(ex_offset);
    prev_ex_ = std::move(ex);
  }

  vec3 push_pull(uint32_t e, vec3 h_down) {
    const Element& el = elements_[e];
    const vec3 h = h_down + h_link_[e];
    h_total_[e] = h;
    const InputPolygon& poly = scene_.polygons[el.polygon];
    vec3 b;
    if (el.leaf()) {
      h_total_[e] = h * closure_[e];
      b = poly.emission + poly.reflectance * h_total_[e];
    } else {
      b = vec3(0.0f);
      for (uint32_t c = el.first_child; c < el.first_child + 4; ++c)
        b += (elements_[c].area / std::max(el.area, 1e-30f)) * push_pull(c, h);
    }
    b_new_[e] = b;
    return b;
  }

  const Scene& scene_;
  Params p_;
  std::vector<vec3> normals_;
  float eps_ = 0, min_area_ = 0;
  float ray_eps_ = 0, ray_max_ = 0;
  std::vector<uint8_t> emitter_;
  RayScene rays_;  // Embree over the occluding polygons (ray_scene.h)
  std::vector<Element> elements_;
  std::vector<Interaction> links_;
  std::vector<uint32_t> offset_, src_;
  std::vector<float> weight_, vis_, closure_;
  // compute_closure: per element, the weight sums and (leaves) E; the last pass's exact links.
  std::vector<double> all_w_, mc_w_, own_ff_;
  std::vector<vec3> corners_;  // [element][4]
  std::vector<uint32_t> prev_ex_offset_;
  std::vector<Exact> prev_ex_;
  std::vector<vec3> h_link_, h_total_, b_new_;
};

}  // namespace

namespace {
// Exact form factor from a differential area (point x, unit normal n) to a polygon, without
// occlusion (Lambert's contour integral): F = 1/(2π) Σ_edges θ_i · (n · unit(r_i × r_i+1)).
// The polygon is first clipped to the half-space in front of x, so a source straddling the
// receiver's horizon counts only its visible part. Summed over surfaces that close around x
// it is exactly 1, which is what makes the white furnace come out right.
float point_polygon(const vec3& x, const vec3& n, const vec3* q, uint32_t count) {
  vec3 clipped[8];
  uint32_t m = 0;
  const float eps = 1e-7f;
  for (uint32_t i = 0; i < count; ++i) {
    const vec3& a = q[i];
    const vec3& b = q[(i + 1) % count];
    const float da = glm::dot(a - x, n), db = glm::dot(b - x, n);
    if (da > eps) clipped[m++] = a;
    if ((da > eps) != (db > eps)) {
      const float t = (eps - da) / (db - da);
      clipped[m++] = a + t * (b - a);
    }
  }
  if (m < 3) return 0.0f;
  float sum = 0.0f;
  for (uint32_t i = 0; i < m; ++i) {
    const vec3 r0 = clipped[i] - x, r1 = clipped[(i + 1) % m] - x;
    const vec3 c = glm::cross(r0, r1);
    const float cl = glm::length(c);
    if (cl <= 0.0f) continue;
    const float cosang = glm::dot(r0, r1) / (glm::length(r0) * glm::length(r1));
    sum += std::acos(std::clamp(cosang, -1.0f, 1.0f)) * glm::dot(n, c) / cl;
  }
  return std::fabs(sum) / (2.0f * kPi);
}

uint32_t element_corners(const InputPolygon& poly, const Element& e, vec3* out) {
  for (uint32_t k = 0; k < poly.vertex_count; ++k) out[k] = polygon_point(poly, e.st[k]);
  return poly.vertex_count;
}

// The mean over a's sample points sa[0..ka) of the point form factor to b (corners
// cb[0..kb), unit normal nb, centre cb_centre); lo and hi widened by each point's value.
float mean_point_ff(const vec3* sa, uint32_t ka, const vec3& na, const vec3* cb, uint32_t kb, const vec3& nb,
                    const vec3& cb_centre, float* lo, float* hi) {
  float sum = 0;
  for (uint32_t i = 0; i < ka; ++i) {
    // Only the front of b emits: a point behind b's plane sees its back.
    const float f = glm::dot(sa[i] - cb_centre, nb) <= 0.0f ? 0.0f : point_polygon(sa[i], na, cb, kb);
    sum += f;
    *lo = std::min(*lo, f);
    *hi = std::max(*hi, f);
  }
  return sum / float(ka);
}

float form_factor_n(const Scene& scene, const Element& a, const Element& b, const vec3& na, const vec3& nb,
                    uint32_t samples, float* spread) {
  const InputPolygon& pa = scene.polygons[a.polygon];
  const InputPolygon& pb = scene.polygons[b.polygon];
  vec3 sa[16], corners[4];
  samples = std::clamp(samples, 1u, 4u);
  const uint32_t ka = sample_points(pa, a, samples, sa);
  const uint32_t kc = element_corners(pb, b, corners);
  float lo = 1e30f, hi = 0;
  const float mean = mean_point_ff(sa, ka, na, corners, kc, nb, b.centre, &lo, &hi);
  if (spread) {
    // The spread also looks at the centre and near the corners (10 % in from each), where
    // a symmetric set of samples can agree while the form factor varies.
    vec3 ca[4], more[5];
    const uint32_t kca = element_corners(pa, a, ca);
    const vec3 centre = polygon_point(pa, element_centre_st(pa, a));
    for (uint32_t k = 0; k <= kca; ++k) more[k] = k < kca ? centre + 0.9f * (ca[k] - centre) : centre;
    (void)mean_point_ff(more, kca + 1, na, corners, kc, nb, b.centre, &lo, &hi);
    *spread = hi - lo;
  }
  return mean;
}

}  // namespace

float form_factor(const Scene& scene, const Element& a, const Element& b, uint32_t samples, float* spread) {
  return form_factor_n(scene, a, b, polygon_normal(scene.polygons[a.polygon]),
                       polygon_normal(scene.polygons[b.polygon]), samples, spread);
}

Solution solve(const Scene& scene, const Params& params) { return Solver(scene, params).run(); }

}  // namespace triage::content::radiosity
