// Hierarchical radiosity and perceptual mesh simplification (METHOD.md §5).
#include <gtest/gtest.h>

#include <cstring>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <set>

#include "support/radiosity_scenes.h"
#include "triage/content/elevation.h"
#include "triage/content/obj_import.h"
#include "triage/content/pack_writer.h"
#include "triage/content/procedural.h"
#include "triage/content/radiosity.h"
#include "triage/content/scene_cook.h"
#include "triage/content/simplify.h"
#include "triage/pack_reader.h"
#include "triage/platform/threads.h"

using namespace triage;
using namespace triage::content;
using namespace triage::content::radiosity;
using glm::vec3;

namespace {
// Corners counter-clockwise seen from the side the quad faces.
InputPolygon quad(vec3 a, vec3 b, vec3 c, vec3 d, vec3 rho, vec3 e) {
  InputPolygon p;
  p.p[0] = a;
  p.p[1] = b;
  p.p[2] = c;
  p.p[3] = d;
  p.reflectance = rho;
  p.emission = e;
  return p;
}

// The inside of the unit cube, every face facing in.
Scene closed_box(const vec3 rho[6], const vec3 e[6]) {
  Scene s;
  s.polygons.push_back(quad({0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, rho[0], e[0]));  // z = 0, +z
  s.polygons.push_back(quad({0, 0, 1}, {0, 1, 1}, {1, 1, 1}, {1, 0, 1}, rho[1], e[1]));  // z = 1, -z
  s.polygons.push_back(quad({0, 0, 0}, {0, 0, 1}, {1, 0, 1}, {1, 0, 0}, rho[2], e[2]));  // y = 0, +y
  s.polygons.push_back(quad({0, 1, 0}, {1, 1, 0}, {1, 1, 1}, {0, 1, 1}, rho[3], e[3]));  // y = 1, -y
  s.polygons.push_back(quad({0, 0, 0}, {0, 1, 0}, {0, 1, 1}, {0, 0, 1}, rho[4], e[4]));  // x = 0, +x
  s.polygons.push_back(quad({1, 0, 0}, {1, 0, 1}, {1, 1, 1}, {1, 1, 0}, rho[5], e[5]));  // x = 1, -x
  return s;
}

Params fine(float eps = 1e-4f) {
  Params p;
  p.bf_epsilon = eps;
  p.min_area = 1e-4f;
  p.parallel = platform::parallel_for();
  return p;
}

double mean_leaf_luma(const Solution& s, uint32_t polygon) {
  double sum = 0, area = 0;
  for (const Element& e : s.elements)
    if (e.leaf() && e.polygon == polygon) {
      sum += luma(e.radiosity) * e.area;
      area += e.area;
    }
  return sum / area;
}
}  // namespace

TEST(Radiosity, InwardNormals) {
  vec3 rho[6], e[6];
  std::fill(rho, rho + 6, vec3(0.5f));
  std::fill(e, e + 6, vec3(1.0f));
  const Scene s = closed_box(rho, e);
  const vec3 want[6] = {{0, 0, 1}, {0, 0, -1}, {0, 1, 0}, {0, -1, 0}, {1, 0, 0}, {-1, 0, 0}};
  for (int i = 0; i < 6; ++i)
    EXPECT_NEAR(glm::distance(polygon_normal(s.polygons[i]), want[i]), 0.0f, 1e-6f) << i;
}

TEST(Radiosity, WhiteFurnaceEverywhere) {
  vec3 rho[6], e[6];
  std::fill(rho, rho + 6, vec3(0.6f, 0.5f, 0.3f));
  std::fill(e, e + 6, vec3(1.0f, 2.0f, 0.5f));
  const Solution s = solve(closed_box(rho, e), fine());
  ASSERT_GT(s.leaf_count, 100u) << "the test should exercise a refined hierarchy";
  const vec3 exact = vec3(1.0f, 2.0f, 0.5f) / (vec3(1.0f) - vec3(0.6f, 0.5f, 0.3f));
  for (const Element& el : s.elements) {
    if (!el.leaf()) continue;
    for (int c = 0; c < 3; ++c) ASSERT_NEAR(el.radiosity[c], exact[c], 0.01f * exact[c]) << "channel " << c;
  }
}

TEST(Radiosity, ParallelSquaresFormFactorAndReciprocity) {
  // Emitter at z = 0 facing +z, a perfect reflector at z = 1 facing -z: the receiver's mean
  // radiosity is the form factor between two coaxial unit squares a unit apart.
  Scene s;
  s.polygons.push_back(quad({0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, vec3(0.0f), vec3(1.0f)));
  s.polygons.push_back(quad({0, 0, 1}, {0, 1, 1}, {1, 1, 1}, {1, 0, 1}, vec3(0.999f), vec3(0.0f)));
  const Solution sol = solve(s, fine());
  EXPECT_NEAR(mean_leaf_luma(sol, 1) / 0.999, 0.19982, 0.02 * 0.19982);
  // Reciprocity on every link: A_p F_pq = A_q F_qp.
  ASSERT_FALSE(sol.links.empty());
  for (const Interaction& l : sol.links) {
    const double ap = sol.elements[l.a].area * l.f_ab, aq = sol.elements[l.b].area * l.f_ba;
    EXPECT_NEAR(ap, aq, 0.02 * std::max(ap, aq) + 1e-9) << l.a << " " << l.b;
  }
  // The form factor function on its own, root to root: 4x4 samples, still within 2 %.
  Element a, b;
  a.polygon = 0;
  b.polygon = 1;
  const glm::vec2 st[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  std::copy(st, st + 4, a.st);
  std::copy(st, st + 4, b.st);
  a.centre = {0.5f, 0.5f, 0.0f};
  b.centre = {0.5f, 0.5f, 1.0f};
  a.area = b.area = 1.0f;
  EXPECT_NEAR(form_factor(s, a, b, 4), 0.19982f, 0.02f * 0.19982f);
  EXPECT_NEAR(form_factor(s, a, b, 4), form_factor(s, b, a, 4), 1e-6f) << "equal areas: F_ab = F_ba";
}

TEST(Radiosity, EnergyBalanceInAClosedScene) {
  vec3 rho[6] = {vec3(0.8f), vec3(0.2f), vec3(0.5f), vec3(0.7f, 0.3f, 0.3f), vec3(0.3f, 0.7f, 0.3f),
                 vec3(0.6f)};
  vec3 e[6] = {};
  e[1] = vec3(5.0f);  // the ceiling emits
  const Solution s = solve(closed_box(rho, e), fine());
  const Scene scene = closed_box(rho, e);
  for (int c = 0; c < 3; ++c) {
    const triage::test::PowerBalance b = triage::test::power_balance(scene, s, c);
    EXPECT_NEAR(b.absorbed, b.emitted, 0.01 * b.emitted) << "channel " << c;
  }
}

TEST(Radiosity, OccluderCastsAShadow) {
  Scene s;
  // Floor 4 x 4 at y = 0 facing up, a small emitter at y = 2 facing down, a blocker at y = 1.
  s.polygons.push_back(quad({-2, 0, -2}, {-2, 0, 2}, {2, 0, 2}, {2, 0, -2}, vec3(0.5f), vec3(0.0f)));
  s.polygons.push_back(quad({-0.25f, 2, -0.25f}, {0.25f, 2, -0.25f}, {0.25f, 2, 0.25f}, {-0.25f, 2, 0.25f},
                            vec3(0.0f), vec3(10.0f)));
  // The blocker, both sides (one quad each way).
  s.polygons.push_back(
      quad({-0.5f, 1, -0.5f}, {0.5f, 1, -0.5f}, {0.5f, 1, 0.5f}, {-0.5f, 1, 0.5f}, vec3(0.5f), vec3(0.0f)));
  s.polygons.push_back(
      quad({-0.5f, 1, -0.5f}, {-0.5f, 1, 0.5f}, {0.5f, 1, 0.5f}, {0.5f, 1, -0.5f}, vec3(0.5f), vec3(0.0f)));
  const Solution sol = solve(s, fine(1e-4f));
  double under = 0, au = 0, outside = 0, ao = 0;
  for (const Element& el : sol.elements) {
    if (!el.leaf() || el.polygon != 0) continue;
    const float r = std::max(std::fabs(el.centre.x), std::fabs(el.centre.z));
    if (r < 0.2f) {
      under += luma(el.radiosity) * el.area;
      au += el.area;
    } else if (r > 1.2f && r < 1.6f) {
      outside += luma(el.radiosity) * el.area;
      ao += el.area;
    }
  }
  ASSERT_GT(au, 0);
  ASSERT_GT(ao, 0);
  EXPECT_LT(under / au, 0.2 * (outside / ao)) << "the blocker's umbra is dark";
  // Visibility was partial on some links (the penumbra) and zero on others.
  bool partial = false, blocked = false;
  for (const Interaction& l : sol.links) {
    partial = partial || (l.visibility > 0 && l.visibility < 1);
    blocked = blocked || l.visibility == 0;
  }
  EXPECT_TRUE(partial);
  EXPECT_TRUE(blocked);
}

namespace {
// Two mirror-image floors under one light: identical lighting, different textures.
struct TwinFloors {
  Scene scene;
  Solution sol;
  TwinFloors() {
    scene.polygons.push_back(quad({-2, 0, -1}, {-2, 0, 1}, {0, 0, 1}, {0, 0, -1}, vec3(0.5f), vec3(0.0f)));
    scene.polygons.push_back(quad({0, 0, -1}, {0, 0, 1}, {2, 0, 1}, {2, 0, -1}, vec3(0.5f), vec3(0.0f)));
    scene.polygons.push_back(quad({-0.2f, 1, -0.2f}, {0.2f, 1, -0.2f}, {0.2f, 1, 0.2f}, {-0.2f, 1, 0.2f},
                                  vec3(0.0f), vec3(20.0f)));
    for (InputPolygon& p : scene.polygons)
      for (uint32_t k = 0; k < 4; ++k) p.uv[k] = {p.p[k].x, p.p[k].z};
    scene.polygons[0].texture = 0;
    scene.polygons[1].texture = 1;
    sol = solve(scene, fine(2e-4f));
  }
  size_t shown_on(const std::vector<uint32_t>& shown, uint32_t polygon) const {
    return size_t(std::count_if(shown.begin(), shown.end(),
                                [&](uint32_t i) { return sol.elements[i].polygon == polygon; }));
  }
};
}  // namespace

TEST(Simplify, ConstraintOrderExactCountsAndChildrenFirst) {
  const TwinFloors t;
  const std::vector<Element>& els = t.sol.elements;
  const std::vector<uint32_t> order = simplify::collapse_order(els, simplify::photometric_criterion(els));
  const size_t leaves = simplify::leaf_count(els);
  ASSERT_GT(leaves, 300u);
  // Every internal node once, after all its internal children.
  std::vector<size_t> pos(els.size(), SIZE_MAX);
  for (size_t k = 0; k < order.size(); ++k) pos[order[k]] = k;
  size_t internal = 0;
  for (uint32_t i = 0; i < els.size(); ++i) {
    if (els[i].leaf()) continue;
    ++internal;
    ASSERT_NE(pos[i], SIZE_MAX);
    for (uint32_t c = els[i].first_child; c < els[i].first_child + 4; ++c)
      if (!els[c].leaf()) {
        EXPECT_LT(pos[c], pos[i]) << "node " << i << " before its child " << c;
      }
  }
  EXPECT_EQ(order.size(), internal);
  // Exact counts: every N reachable by whole collapses is hit exactly, others from below.
  for (size_t n : {leaves, leaves - 3, leaves - 300, size_t(100) + (leaves - 100) % 3, size_t(3)}) {
    const size_t k = simplify::collapses_for(leaves, n);
    const std::vector<uint32_t> shown = simplify::displayed_elements(els, order, k);
    EXPECT_EQ(shown.size(), leaves - 3 * k);
    if ((leaves - n) % 3 == 0) {
      EXPECT_EQ(shown.size(), n);
    }
    EXPECT_LE(shown.size(), n);
    EXPECT_GT(shown.size() + 3, n);
  }
  // Walking the order always collapses a p-node (all children displayed leaves at that point).
  std::vector<uint8_t> is_leaf(els.size());
  for (size_t i = 0; i < els.size(); ++i) is_leaf[i] = els[i].leaf();
  for (uint32_t node : order) {
    for (uint32_t c = els[node].first_child; c < els[node].first_child + 4; ++c) ASSERT_TRUE(is_leaf[c]);
    is_leaf[node] = 1;
  }
}

TEST(Simplify, PerceptualKeepsMoreOverFlatThanBusyPhotometricTheSame) {
  const TwinFloors t;
  const std::vector<Element>& els = t.sol.elements;
  // Texture 0 flat (elevation 1), texture 1 busy (the built-in carpet's elevation map).
  const GreyImage flat(64, 64, 1.0f);
  const GreyImage busy =
      elevation_map(luminance_image(content::make_texture(content::TextureKind::Carpet, 128, 3)));
  const PeriodicBoxMean boxes[2] = {PeriodicBoxMean(flat), PeriodicBoxMean(busy)};
  simplify::PerceptualInputs in;
  in.exposure = 2.0f;
  in.elevation = [&](uint32_t polygon, const Element& n) {
    const InputPolygon& p = t.scene.polygons[polygon];
    if (p.texture == kNone) return 1.0f;
    glm::vec2 lo, hi;
    element_uv_bounds(p, n, &lo, &hi);
    return boxes[p.texture].mean(lo.x, lo.y, hi.x, hi.y);
  };
  const size_t leaves = simplify::leaf_count(els);
  const size_t k = simplify::collapses_for(leaves, leaves / 3);
  const auto photo = simplify::displayed_elements(
      els, simplify::collapse_order(els, simplify::photometric_criterion(els)), k);
  const auto perc = simplify::displayed_elements(
      els, simplify::collapse_order(els, simplify::perceptual_criterion(els, in)), k);
  const size_t pf = t.shown_on(photo, 0), pb = t.shown_on(photo, 1);
  const size_t qf = t.shown_on(perc, 0), qb = t.shown_on(perc, 1);
  EXPECT_NEAR(double(pf), double(pb), 0.05 * double(pf + pb)) << "photometric: same lighting, same mesh";
  EXPECT_GT(qf, 2 * qb) << "perceptual: the busy texture masks the gradient";
}

TEST(Simplify, NoShadingCracksAtTVertices) {
  const TwinFloors t;
  const std::vector<Element>& els = t.sol.elements;
  const std::vector<uint32_t> order = simplify::collapse_order(els, simplify::photometric_criterion(els));
  const std::vector<uint32_t> shown = simplify::displayed_elements(els, order, order.size() / 2);
  const simplify::DisplayedMesh mesh = simplify::vertex_radiosity(els, t.scene.polygons, shown);
  // Every displayed corner that lies inside another displayed element's edge must equal the
  // linear interpolation of that edge's end values.
  struct Edge {
    glm::vec2 p, q;
    vec3 vp, vq;
    uint32_t polygon;
  };
  std::vector<Edge> edges;
  for (size_t n = 0; n < shown.size(); ++n) {
    const Element& e = els[shown[n]];
    for (int k = 0; k < 4; ++k)
      edges.push_back({e.st[k], e.st[(k + 1) % 4], mesh.corner_radiosity[n * 4 + k],
                       mesh.corner_radiosity[n * 4 + (k + 1) % 4], e.polygon});
  }
  size_t t_vertices = 0;
  for (size_t n = 0; n < shown.size(); ++n) {
    const Element& e = els[shown[n]];
    for (int k = 0; k < 4; ++k) {
      const glm::vec2 v = e.st[k];
      for (const Edge& ed : edges) {
        if (ed.polygon != e.polygon) continue;
        const glm::vec2 d = ed.q - ed.p;
        const float len2 = glm::dot(d, d);
        const float s = glm::dot(v - ed.p, d) / len2;
        if (s <= 1e-6f || s >= 1 - 1e-6f) continue;
        const glm::vec2 r = v - (ed.p + s * d);
        if (glm::dot(r, r) > 1e-12f) continue;
        ++t_vertices;
        const vec3 want = ed.vp + s * (ed.vq - ed.vp);
        EXPECT_NEAR(glm::distance(mesh.corner_radiosity[n * 4 + k], want), 0.0f, 1e-4f * (1 + luma(want)));
      }
    }
  }
  EXPECT_GT(t_vertices, 0u) << "the simplified mesh should have T-vertices to check";
}

namespace {
content::CookedRadiosity cook_twin(uint32_t elements) {
  TwinFloors t;
  content::SceneSource src;
  src.scene = t.scene;
  src.scene.polygons[0].texture = kNone;
  src.scene.polygons[1].texture = kNone;
  src.objects = {"floors"};
  content::RadiosityCook params;
  params.solver = fine(2e-4f);
  params.elements = elements;
  content::CookedRadiosity r;
  std::string detail;
  EXPECT_EQ(content::cook_radiosity(src, {}, params, r, &detail), Error::Ok) << detail;
  return r;
}
}  // namespace

TEST(RadiosityPack, RoundTripAndValidation) {
  const content::CookedRadiosity r = cook_twin(200);
  content::PackBuilder b;
  b.set_radiosity(&r);
  const std::vector<uint8_t> bytes = b.build();
  std::vector<uint8_t> mem(16 << 20);
  LinearArena arena(mem.data(), mem.size());
  const EngineDesc desc = resolve_desc(EngineDesc{}).value;
  {
    MemorySource src(bytes.data(), bytes.size());
    PackReader reader;
    ASSERT_EQ(reader.open(src, arena, desc), Error::Ok);
    ASSERT_TRUE(reader.has_radiosity());
    const pack::RadiosityHeader& h = reader.radiosity_header();
    EXPECT_EQ(h.element_count, r.elements.size());
    EXPECT_EQ(h.leaf_count, r.leaf_count);
    EXPECT_EQ(h.default_elements, r.default_elements);
    EXPECT_LE(h.default_elements, 200u);
    EXPECT_FLOAT_EQ(h.exposure, r.exposure);
    for (size_t i = 0; i < r.elements.size(); ++i) {
      const Element& a = reader.radiosity_elements()[i];
      EXPECT_EQ(a.parent, r.elements[i].parent);
      EXPECT_EQ(a.first_child, r.elements[i].first_child);
      EXPECT_EQ(a.radiosity, r.elements[i].radiosity);
      EXPECT_NEAR(glm::distance(a.centre, r.elements[i].centre), 0.0f, 1e-5f);
    }
    for (uint32_t o = 0; o < 2; ++o)
      for (size_t k = 0; k < r.order[o].size(); ++k) EXPECT_EQ(reader.collapse_order(o)[k], r.order[o][k]);
    EXPECT_STREQ(reader.object_name(0), "floors");
    // Without materials the cook stores diffuse, flat shading: rd 1, rs 0, the geometric normal.
    ASSERT_NE(reader.polygon_shading(), nullptr);
    for (uint32_t i = 0; i < h.polygon_count; ++i) {
      const SurfaceShading& sh = reader.polygon_shading()[i];
      EXPECT_EQ(sh.rd, 1.0f);
      EXPECT_EQ(sh.rs, 0.0f);
      for (const glm::vec3& n : sh.normal)
        EXPECT_NEAR(glm::distance(n, radiosity::polygon_normal(r.polygons[i])), 0.0f, 1e-6f);
    }
    // The default mesh and its vertex radiosities, as cooked — and still so after the arena
    // serves later allocations (what the reader keeps must not sit in its released scratch).
    void* later = arena.allocate(1 << 20, 16);
    ASSERT_NE(later, nullptr);
    std::memset(later, 0xAB, 1 << 20);
    ASSERT_EQ(r.default_mesh.elements.size(), h.default_elements);
    for (size_t i = 0; i < h.default_elements; ++i) {
      EXPECT_EQ(reader.default_mesh_elements()[i], r.default_mesh.elements[i]);
      for (int k = 0; k < 4; ++k)
        EXPECT_EQ(reader.default_mesh_corners()[i * 4 + k], r.default_mesh.corner_radiosity[i * 4 + k]);
    }
  }
  arena.reset();
  // An order that puts a parent before its child is refused even with valid checksums:
  // rebuild the pack from a tampered cook.
  content::CookedRadiosity bad = r;
  std::reverse(bad.order[0].begin(), bad.order[0].end());
  std::sort(bad.keys[0].begin(), bad.keys[0].end());  // keys still ascending, order now wrong
  content::PackBuilder bb;
  bb.set_radiosity(&bad);
  const std::vector<uint8_t> bad_bytes = bb.build();
  MemorySource bsrc(bad_bytes.data(), bad_bytes.size());
  PackReader br;
  EXPECT_EQ(br.open(bsrc, arena, desc), Error::PackCorrupt);
  // A default mesh naming an element that is not displayed, likewise.
  content::CookedRadiosity bad3 = r;
  bad3.default_mesh.elements[0] = 0;  // a root, which has children
  content::PackBuilder b3;
  b3.set_radiosity(&bad3);
  const std::vector<uint8_t> bad3_bytes = b3.build();
  MemorySource b3src(bad3_bytes.data(), bad3_bytes.size());
  EXPECT_EQ(br.open(b3src, arena, desc), Error::PackCorrupt);
  // Shading that is not a material (rd + rs > 1, a zero normal, a count that does not match
  // the polygons), likewise.
  for (int lie = 0; lie < 3; ++lie) {
    content::CookedRadiosity bad4 = r;
    if (lie == 0) bad4.shading[0].rs = 0.5f;  // with rd = 1
    if (lie == 1) bad4.shading[1].normal[2] = glm::vec3(0.0f);
    if (lie == 2) bad4.shading.pop_back();
    content::PackBuilder b4;
    b4.set_radiosity(&bad4);
    const std::vector<uint8_t> bad4_bytes = b4.build();
    MemorySource b4src(bad4_bytes.data(), bad4_bytes.size());
    EXPECT_EQ(br.open(b4src, arena, desc), Error::PackCorrupt) << "lie " << lie;
  }
  // A child pointing at the wrong parent, likewise.
  content::CookedRadiosity bad2 = r;
  bad2.elements.back().parent = 0;
  content::PackBuilder b2;
  b2.set_radiosity(&bad2);
  const std::vector<uint8_t> bad2_bytes = b2.build();
  MemorySource b2src(bad2_bytes.data(), bad2_bytes.size());
  EXPECT_EQ(br.open(b2src, arena, desc), Error::PackCorrupt);
}

TEST(RadiosityPack, EveryTruncationAndFlippedByteIsRejected) {
  // A small lit box: a few dozen elements, every radiosity section present.
  vec3 rho[6], e[6] = {};
  std::fill(rho, rho + 6, vec3(0.5f));
  e[1] = vec3(3.0f);
  content::SceneSource src;
  src.scene = closed_box(rho, e);
  src.objects = {"box"};
  content::RadiosityCook params;
  params.solver.bf_epsilon = 2e-3f;
  params.elements = 20;
  content::CookedRadiosity r;
  std::string detail;
  ASSERT_EQ(content::cook_radiosity(src, {}, params, r, &detail), Error::Ok) << detail;
  ASSERT_GT(r.elements.size(), 6u);
  content::PackBuilder b;
  b.set_radiosity(&r);
  const std::vector<uint8_t> bytes = b.build();
  std::vector<uint8_t> mem(4 << 20);
  LinearArena arena(mem.data(), mem.size());
  const EngineDesc desc = resolve_desc(EngineDesc{}).value;
  auto open = [&](const std::vector<uint8_t>& v) {
    MemorySource s(v.data(), v.size());
    PackReader reader;
    const Error err = reader.open(s, arena, desc);
    arena.reset();
    return err;
  };
  ASSERT_EQ(open(bytes), Error::Ok);
  for (size_t n = 0; n < bytes.size(); n += 7) {
    std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + long(n));
    ASSERT_EQ(open(cut), Error::PackTruncated) << "length " << n;
  }
  for (size_t i = 0; i < bytes.size(); i += 3) {
    std::vector<uint8_t> bad = bytes;
    bad[i] ^= 0x10;
    ASSERT_NE(open(bad), Error::Ok) << "flip at " << i;
  }
}

TEST(ObjImport, MalformedFilesGetSpecificErrors) {
  char tmpl[] = "/tmp/triage-obj-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  auto write = [&](const char* name, const char* text) {
    FILE* f = std::fopen((dir + "/" + name).c_str(), "w");
    std::fputs(text, f);
    std::fclose(f);
    return dir + "/" + name;
  };
  content::ObjScene scene;
  std::string detail;
  EXPECT_EQ(content::load_obj(dir + "/none.obj", scene, &detail), Error::FileNotFound);
  EXPECT_EQ(content::load_obj(write("empty.obj", "# nothing\nv 0 0 0\n"), scene, &detail),
            Error::InvalidArgument);
  EXPECT_NE(detail.find("no faces"), std::string::npos) << detail;
  EXPECT_EQ(content::load_obj(write("badidx.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"), scene, &detail),
            Error::InvalidArgument);
  EXPECT_NE(detail.find("vertex index"), std::string::npos) << detail;
  // A non-planar quad becomes two triangles; a pentagon a fan of three.
  ASSERT_EQ(
      content::load_obj(
          write("shapes.obj",
                "v 0 0 0\nv 1 0 0\nv 1 1 0.5\nv 0 1 0\nv 2 0 0\nv 3 0 0\nv 3.5 1 0\nv 2.5 2 0\nv 1.5 1 0\n"
                "f 1 2 3 4\nf 5 6 7 8 9\n"),
          scene, &detail),
      Error::Ok)
      << detail;
  EXPECT_EQ(scene.polygons.size(), 5u);
  for (const InputPolygon& p : scene.polygons) EXPECT_EQ(p.vertex_count, 3u);
  // A planar convex quad stays a quad.
  ASSERT_EQ(
      content::load_obj(write("quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"), scene, &detail),
      Error::Ok);
  ASSERT_EQ(scene.polygons.size(), 1u);
  EXPECT_EQ(scene.polygons[0].vertex_count, 4u);
  std::filesystem::remove_all(dir);
}
