// Radiosity mesh simplification to an exact element budget (paper §5.4, METHOD.md §5), and
// the vertex radiosities the display interpolates. Works on the element hierarchy of a
// radiosity solution (or the same hierarchy loaded from a pack).
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "triage/perception.h"
#include "triage/radiosity.h"

namespace triage::simplify {

using radiosity::Element;
using radiosity::InputPolygon;

enum class Criterion : uint8_t { Photometric, Perceptual };

// dB of an internal node: the mean absolute difference between its children's radiosity and
// its own, ¼ Σ |Y(B_c) − Y(B_I)| — the error shown when the children are replaced by the
// parent. [ours] METHOD.md's |B_I − ¼ Σ B_c| is identically 0 here, since the push-pull
// solver makes a parent the area-weighted mean of its children.
// Photometric criterion: dB / B (paper: the old threshold criterion).
std::vector<float> photometric_criterion(const std::vector<Element>& elements);

// Perceptual criterion: dL / (TVI(L) · Elevation₀), with L and dL the node's radiosity through
// the display model (exposure × Y(B), clamped, quantised, to cd/m²) and Elevation₀ the mean
// elevation of the polygon's texture at level 0 over the node's area (1 when untextured).
struct PerceptualInputs {
  perception::DisplayModel display{};
  float exposure = 1.0f;  // scene radiosity -> display value
  // Mean level-0 elevation of `polygon`'s texture over the node's corners (in the polygon's
  // parametric space); return 1 for an untextured polygon.
  std::function<float(uint32_t polygon, const Element& node)> elevation;
};
std::vector<float> perceptual_criterion(const std::vector<Element>& elements, const PerceptualInputs& in);

// The constraint-based order: every internal node once, ascending by its key, where a
// node's key is the max of its own criterion and its children's keys, so every node comes
// after its children (ties: deeper first, then index). Walking it and collapsing each node
// met is always a p-node collapse. `keys_out` (optional) receives the keys in order.
std::vector<uint32_t> collapse_order(const std::vector<Element>& elements,
                                     const std::vector<float>& criterion,
                                     std::vector<float>* keys_out = nullptr);

size_t leaf_count(const std::vector<Element>& elements);
// How many nodes of the order to collapse for at most `target` elements: each collapse
// removes 3 (4 children become 1), so the result is the largest count <= target reachable,
// `leaves - 3k`, which is `target` itself whenever (leaves - target) is a multiple of 3.
size_t collapses_for(size_t leaves, size_t target);
// The threshold criterion (the paper's old method) as a prefix of the photometric order:
// a node collapses when it and every node below it are under the threshold.
size_t collapses_for_threshold(const std::vector<float>& keys_in_order, float threshold);

// The displayed elements after collapsing the first `collapses` nodes of `order`: a node is
// shown when it is not collapsed away and none of its ancestors is collapsed. Sorted by index.
std::vector<uint32_t> displayed_elements(const std::vector<Element>& elements,
                                         const std::vector<uint32_t>& order, size_t collapses);

// Per displayed element, the radiosity at each corner (3 or 4): the area-weighted mean of the
// displayed elements sharing that corner, then at T-vertices (a corner lying inside a
// coarser neighbour's edge) replaced by the interpolation along that edge, so Gouraud
// shading shows no crack where a coarse element meets finer ones. Coarse to fine, so a
// T-vertex of a T-vertex is consistent too.
struct DisplayedMesh {
  std::vector<uint32_t> elements;           // displayed element indices
  std::vector<glm::vec3> corner_radiosity;  // 4 per displayed element (the 4th unused for triangles)
};
DisplayedMesh vertex_radiosity(const std::vector<Element>& elements,
                               const std::vector<InputPolygon>& polygons,
                               const std::vector<uint32_t>& displayed);

}  // namespace triage::simplify
