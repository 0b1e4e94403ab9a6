// The decision-theoretic resource allocator (METHOD.md §1): rendering actions, each with an
// ordered list of approximations (0 = best) that have a cost against one hard budget and a
// utility q <= 0 (0 = the gold standard). The decision maximises Σ q under the budget by
// the greedy on quality lost per unit of cost, over the upper concave hull of each action's
// (cost, quality) points, and certifies it: the greedy over hull steps is the LP
// relaxation's optimum but for one fractional step t*, so OPT <= Q + gap_bound with
// gap_bound = ΔQ(t*) (1 - θ), θ the fraction of t* the LP would take. Generic: textures
// (sub-pyramids), environment maps (shown or not) and meshes use the same class.
//
// Incremental [ours]: seeded with the previous decision, the allocator repairs it to the
// same state the greedy from the gold standard reaches (the shortest prefix, in ratio
// order, of hull steps that fits), with work proportional to what changed.
// No heap allocation: every array is taken from an arena at init().
#pragma once

#include <cstdint>

#include "triage/arena.h"
#include "triage/containers.h"
#include "triage/error.h"

namespace triage {

struct AllocationResult {
  double quality = 0;     // Σ_k q_k(j_k) of the decision (<= 0)
  uint64_t cost = 0;      // Σ_k c_k(j_k)
  double gap_bound = 0;   // OPT - quality <= gap_bound (>= 0)
  uint32_t heap_ops = 0;  // steps applied or undone: the decision's work
  bool fits = true;       // false: even every action at its coarsest is over the budget
  uint64_t reserved = 0;  // held back from the budget by the caller (the texture manager's transient)
};

class ResourceAllocator {
 public:
  static constexpr uint32_t kMaxApproximations = 255;  // hull indices are bytes

  // Room for `max_actions` actions of up to `max_approximations` approximations each.
  [[nodiscard]] Error init(LinearArena& arena, uint32_t max_actions, uint32_t max_approximations = 16);
  uint32_t max_approximations() const { return stride_; }
  uint32_t capacity() const { return capacity_; }

  // Starts describing a decision over `action_count` actions (all must then be set).
  [[nodiscard]] Error begin(uint32_t action_count);
  // Action k: approximations first..count-1 are allowed (first: the best worth having, e.g.
  // the finest level visible; count - 1: the coarsest, always affordable). cost[j] and
  // quality[j] are read for j in [first, count); a quality that is not finite is refused
  // (InvalidArgument). A coarser approximation that costs no less than a finer one is
  // dominated and never chosen.
  [[nodiscard]] Error set_action(uint32_t k, uint32_t first, uint32_t count, const uint64_t* cost,
                                 const float* quality);
  // Chooses one approximation per action, written to choice[k]. seed (optional): the
  // previous decision, any values; the result does not depend on it, only the work does.
  // Returns BudgetExceeded (choice: every action at its coarsest, result.fits = false) when
  // even that does not fit.
  [[nodiscard]] Error decide(uint64_t budget, const uint32_t* seed, uint32_t* choice,
                             AllocationResult* result);

  // One hull step of an action: from hull point pos to pos + 1.
  struct Step {
    float ratio;  // quality lost per unit of cost saved (the float the hull was built on)
    uint32_t action;
    uint32_t pos;
  };

 private:
  struct MinRatio {  // heap top = smallest ratio (ties: lowest action)
    bool operator()(const Step& a, const Step& b) const {
      return a.ratio != b.ratio ? a.ratio > b.ratio : a.action > b.action;
    }
  };
  struct MaxRatio {  // heap top = largest ratio (ties: highest action)
    bool operator()(const Step& a, const Step& b) const {
      return a.ratio != b.ratio ? a.ratio < b.ratio : a.action < b.action;
    }
  };
  static bool before(const Step& a, const Step& b) {  // a precedes b in the greedy's order
    return a.ratio != b.ratio ? a.ratio < b.ratio : a.action < b.action;
  }
  Step step(uint32_t k, uint32_t pos) const;
  uint64_t step_cost(uint32_t k, uint32_t pos) const;
  double step_loss(uint32_t k, uint32_t pos) const;
  void push_down(uint32_t k);
  void push_up(uint32_t k);
  void apply(uint32_t k, uint64_t* cost, uint32_t* ops);
  void undo(uint32_t k, uint64_t* cost, uint32_t* ops);
  bool top_down(Step* s);
  bool top_up(Step* s);

  uint32_t capacity_ = 0, count_ = 0, stride_ = 16;
  uint8_t* hull_j_ = nullptr;   // [capacity][kMax]: approximation index of hull point p
  uint8_t* hull_n_ = nullptr;   // [capacity]: hull points
  uint8_t* pos_ = nullptr;      // [capacity]: current hull point
  uint64_t* hull_c_ = nullptr;  // [capacity][kMax]
  float* hull_q_ = nullptr;     // [capacity][kMax]
  // [capacity][kMax]: segment_ratio of the step from hull point p. Derivable from hull_c_ and
  // hull_q_; kept because step() runs for every heap push: recomputed there it was 2-6 %
  // slower (1 000 x 11 from the gold standard 95-96 us against 93 us; the target is 0.1 ms).
  float* hull_r_ = nullptr;
  BinaryHeap<Step, MinRatio> down_;  // each action's next step (lazy: stale entries skipped)
  BinaryHeap<Step, MaxRatio> up_;    // each action's last applied step
};

}  // namespace triage
