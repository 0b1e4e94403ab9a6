// Radiosity mesh simplification to an exact element budget (paper §5.4, METHOD.md §5): the
// criteria and the collapse orders the content tool cooks into the pack. Works on the element
// hierarchy of a radiosity solution. Choosing the elements shown for a budget from an order,
// and their vertex radiosities, is the engine's (triage/mesh.h) and is re-exported here.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "triage/mesh.h"
#include "triage/perception.h"

namespace triage::content::simplify {

using mesh::collapses_for;
using mesh::displayed_elements;
using mesh::DisplayedMesh;
using mesh::Element;
using mesh::InputPolygon;
using mesh::leaf_count;
using mesh::vertex_radiosity;

enum class Criterion : uint8_t { Photometric, Perceptual };

// dB of an internal node: the mean absolute difference between its children's radiosity and
// its own, ¼ Σ |Y(B_c) − Y(B_I)| — the error shown when the children are replaced by the
// parent. [ours] METHOD.md's |B_I − ¼ Σ B_c| is identically 0 here, since the push-pull
// solver makes a parent the area-weighted mean of its children.
// Photometric criterion: dB / B (paper: the old threshold criterion).
std::vector<float> photometric_criterion(const std::vector<Element>& elements);

// Perceptual criterion: how visible the error of collapsing node I is, over its extent,
//   A_I · d_I^β,  d_I = D_I / (TVI(L_I) · M_I),
// with L the radiosity through the display model (exposure × Y(B), clamped, quantised, to
// cd/m²), d the error in threshold units and M_I >= 1 the masking by the polygon's texture (the
// `elevation` callback; 1 when untextured). The paper's form (METHOD.md §5) is d alone, with
// D_I = dL_I over the children and M the mean level-0 elevation. [ours, issue 21;
// docs/radiosity.md measures each term]
//  - A_I, the node's area: the error is seen over the whole node, and every collapse saves the
//    same 3 elements, so the least visible loss per element saved is the least pooled error.
//  - β = 2, Minkowski pooling of the threshold-scaled error over the node's area (the VDP's
//    summation over space; with β = 1 a wide gradient far below threshold outweighs a small
//    element across a shadow's edge seen at once).
//  - D_I over the leaves below, the area-weighted mean of |L_leaf − L_I|: the error against the
//    full solution, which a collapse of nodes that were collapsed before shows, not only its
//    step from the children.
struct PerceptualInputs {
  perception::DisplayModel display{};
  float exposure = 1.0f;  // scene radiosity -> display value
  // The threshold elevation `polygon`'s texture gives the error of collapsing `node` (>= 1);
  // return 1 for an untextured polygon. The cook's: scene_cook.h, RadiosityCook::masking.
  std::function<float(uint32_t polygon, const Element& node)> elevation;
  bool area_weighted = true;          // × A_I (false: the paper's)
  bool leaf_error = true;             // D over the leaves below (false: dL over the children, the paper's)
  float pooling_beta = kPoolingBeta;  // β; 1: d itself (the paper's)
  static constexpr float kPoolingBeta = 2.0f;
};
std::vector<float> perceptual_criterion(const std::vector<Element>& elements, const PerceptualInputs& in);

// The constraint-based order: every internal node once, ascending by its key, where a
// node's key is the max of its own criterion and its children's keys, so every node comes
// after its children (ties: deeper first, then index). Walking it and collapsing each node
// met is always a p-node collapse. `keys_out` (optional) receives the keys in order.
std::vector<uint32_t> collapse_order(const std::vector<Element>& elements,
                                     const std::vector<float>& criterion,
                                     std::vector<float>* keys_out = nullptr);

// The threshold criterion (the paper's old method) as a prefix of the photometric order:
// a node collapses when it and every node below it are under the threshold.
size_t collapses_for_threshold(const std::vector<float>& keys_in_order, float threshold);

}  // namespace triage::content::simplify
