// Environment maps for glossy and specular materials (METHOD.md §3): cube-map geometry, the
// normalised Phong lobe prefilter (Kautz et al. 2000) as the CPU reference the GPU
// prefilter is tested against, the face size a lobe needs, and the quality terms of the
// decision: the diffuse error's luminance factor with a specular lobe present (TVI of both
// lobes), and the environment map's error ε_E. No GL. Reference/evaluation code: the cube
// maps here live on the heap (the renderer's live in preallocated GL slots).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "triage/allocator.h"
#include "triage/perception.h"

namespace triage::envmap {

// GL's cube-map faces in order: +X, -X, +Y, -Y, +Z, -Z. (u, v) in [0, 1] over a face, texel
// centres at (x + 0.5) / size; the direction follows the GL specification's face table.
glm::vec3 direction(uint32_t face, float u, float v);
// Solid angle (sr) of texel (x, y) of a face `size` texels wide; the 6·size² texels sum to 4π.
float texel_solid_angle(uint32_t x, uint32_t y, uint32_t size);

// Linear RGB cube map, faces row-major, row 0 at v = 0.
struct CubeMap {
  uint32_t size = 0;
  std::array<std::vector<glm::vec3>, 6> faces;
  CubeMap() = default;
  explicit CubeMap(uint32_t s, glm::vec3 fill = glm::vec3(0.0f));
  glm::vec3& at(uint32_t f, uint32_t x, uint32_t y) { return faces[f][size_t(y) * size + x]; }
  const glm::vec3& at(uint32_t f, uint32_t x, uint32_t y) const { return faces[f][size_t(y) * size + x]; }
  // Nearest texel in direction d (not normalised is fine).
  const glm::vec3& lookup(const glm::vec3& d) const;
};

// Integral of the normalised Phong lobe (n+1)/(2π)·cos^n α over the sphere, as the cube's
// texels discretise it around direction r (1 for a fine enough cube).
float lobe_integral(float n, const glm::vec3& r, uint32_t size);
// F_e(R) = ∫ L(ω) (n+1)/(2π) max(0, R·ω)^n dω over every texel of `in`, at every texel of a
// cube of `out_size`, normalised by the discrete lobe integral so that energy is kept
// exactly (a uniform environment stays uniform). O(out texels × in texels).
CubeMap prefilter_phong(const CubeMap& in, float n, uint32_t out_size);
// The face size that resolves a lobe of exponent n with two texels across its half-width
// (cos^n α = 1/2), rounded up to a power of two within [min_size, max_size]: wider lobes
// need fewer texels.
uint32_t face_size_for_lobe(float n, uint32_t min_size, uint32_t max_size);
// 2×2 box mip of every face (size halves; size 1 stays 1).
CubeMap downsample(const CubeMap& in);
// Solid-angle-weighted mean relative luminance F̄_e.
float mean_luminance(const CubeMap& m);
// Spatial term of ε_E [ours: METHOD §3's "per-pixel difference between the finest and
// coarsest mip levels"]: (1/4π) Σ_texels |Y_fine − Y_coarse(dir)| Δω / F̄_e, the coarse map
// looked up in each fine texel's direction; a contrast, 0 for a uniform environment.
float spatial_difference(const CubeMap& fine, const CubeMap& coarse);
// The same against the map's coarsest level, one texel a face (each face's solid-angle-
// weighted mean), without building the mip chain: no allocation (the renderer calls it on
// the read-back of each map it refreshes).
float spatial_to_coarsest(const CubeMap& fine);
// The same against the map `factor` times coarser (a power of two; each block of factor²
// texels its solid-angle-weighted mean), without allocation: the loss of making the map at a
// smaller face size [ours, issue 20]. 0 for factor 1; spatial_to_coarsest at factor = size.
float spatial_to_coarser(const CubeMap& fine, uint32_t factor);

// What a surface shows: L = rd·T·I + rs·F_e(R) (linear, as the shader computes it).
struct Shading {
  float rd = 1.0f, rs = 0.0f;
  float texture_mean = 1.0f;  // T̄ of the level in use, relative to the texture's mean (1: untextured)
  float light = 0.0f;         // Ī: linear light of the diffuse term
  float env_mean = 0.0f;      // F̄_e: mean linear luminance of the filtered environment map
};
// Display luminance of the diffuse and specular lobes (cd/m²), the display's nonlinearity
// applied to their sum and shared in proportion.
void lobe_luminances(const perception::DisplayModel& display, const Shading& s, float* l_d, float* l_s);
// The diffuse texture error's luminance factor with a specular lobe present (METHOD §3):
// L_d / TVI(L_d + L_s). 0 for a purely specular surface.
float diffuse_factor(const perception::DisplayModel& display, const Shading& s);
// The same through the texels [ours, issue 20]: the level's texels in four quarters of
// luminance (`quartiles[q]`: a quarter's mean over the level's mean, darkest first, as the pack
// records them), each judged where the display shows it. The error is taken as a contrast (a
// texture's detail scales with its texels' brightness: reflectance times light), so a quarter
// at linear value v_q = r_q·rd·T̄·I counts the display's luminance change for a ±10 % change of
// it, over the TVI at its own luminance with the specular light added: a clipped highlight
// shows nothing, a change that stays within one 8-bit code shows nothing, dark quarters count
// at their own (lower) L/TVI. The clip is judged on the diffuse value alone (the specular
// light's mean is not where its highlight is). Equal to the mean's factor where the display is
// linear over the texels (all quarters 1), to the 8-bit rounding of the mean's luminance.
// Quarters all 0 (not recorded) or null: the mean's factor.
float diffuse_factor(const perception::DisplayModel& display, const Shading& s, const float* quartiles);
// The environment map's error ε_E = L_s / TVI(L_d + L_s) × spatial / Ē, with Ē the mean
// elevation (≥ 1) of the diffuse texture level in use (masking by the texture; 1 untextured).
float envmap_error(const perception::DisplayModel& display, const Shading& s, float spatial,
                   float elevation_mean);

// One glossy object competing for an environment-map slot.
struct Candidate {
  float coverage = 0;        // α: share of the frame's pixels
  Shading shading;           // its lobes
  float spatial = 0;         // spatial term of its filtered map (spatial_difference)
  float elevation_mean = 1;  // Ē of its diffuse texture level in use (1 untextured)
};
// q_E = −α·min(ε_E, 3)^p: an object's loss without its map (or with a smaller one) on the
// textures' scale, pooled with the frame's p (TextureManager::error_pooling; p = 1: −α·ε_E,
// METHOD §3) and ε_E counted at most perception::kUncalibratedErrorCeiling (not calibrated
// against the judge, docs/perception.md#one-scale-for-the-frame).
inline float map_quality(float coverage, float error, float pooling) {
  return -coverage * perception::pooled_error(error, pooling, perception::kUncalibratedErrorCeiling);
}

// Which candidates get one of `slots` maps (METHOD §3), by the same ResourceAllocator as
// the textures: two approximations per object, its map (cost 1 slot, q = 0) or none (cost 0,
// q = map_quality(α, ε_E, pooling)), so the maps whose absence would show least give way first. choice[i]: 0
// = a map, 1 = none. ContainerFull when `allocator` holds fewer actions than `count`; InvalidArgument for p
// outside [1, 16].
[[nodiscard]] Error choose_maps(ResourceAllocator& allocator, const perception::DisplayModel& display,
                                const Candidate* candidates, uint32_t count, uint32_t slots, uint32_t* choice,
                                AllocationResult* result = nullptr, float pooling = 1.0f);

// The environment maps as actions of a pool decision (the texture manager's joint decision,
// docs/envmaps.md): `count` actions from the allocator's action `first_action` on, action k's
// `n[k]` approximations (the last: no map, free) at q[k·stride + a] and cost[k·stride + a], of
// which first[k].. are allowed.
struct SlotActions {
  uint32_t first_action = 0, count = 0, stride = 0;
  const float* q = nullptr;
  const uint64_t* cost = nullptr;
  const uint8_t* first = nullptr;
  const uint8_t* n = nullptr;
};
// The slot cap on a decision the allocator has just made (`pick`, `*result`, `*status`):
// while more than `cap` maps are held (not at their last approximation), the held one whose
// release costs least is narrowed to its last approximation and the decision made again, so
// the bytes it would have held go to the others. The optimum under the cap is at most the
// uncapped one; the gap bound is tightened by the slot constraint's Lagrangian: for any price
// λ >= 0 of holding a map, OPT <= λ·cap + Q_λ + gap_λ (the greedy on the penalised qualities),
// tried at the least loss kept and the largest loss the cap took. The maps' actions in the
// allocator are left changed (narrowed, penalised): set them again before another decision. `scratch_pick`
// holds as many entries as `pick`, `scratch_q` `stride`. *cap_loss: what the cap took (the narrowed maps'
// quality less their last's, >= 0).
[[nodiscard]] Error cap_slots(ResourceAllocator& allocator, uint64_t budget, const SlotActions& maps,
                              uint32_t cap, uint32_t* pick, uint32_t* scratch_pick, float* scratch_q,
                              AllocationResult* result, Error* status, double* cap_loss);

}  // namespace triage::envmap
