#include "triage/allocator.h"

#include <cmath>

namespace triage {

namespace {
// Quality lost per unit of cost saved from hull point a to the cheaper point b, as the greedy
// orders it. The hull is built on the same float, so an action's steps are in its hull's
// order. (A hull built on other arithmetic, its quality differences rounded to float, kept
// points whose next step had the smaller ratio; the repair in decide() then took that step
// back and applied it again without end: a budget between the two points' costs hung it.)
float segment_ratio(float qa, float qb, uint64_t ca, uint64_t cb) { return (qa - qb) / float(ca - cb); }
}  // namespace

Error ResourceAllocator::init(LinearArena& arena, uint32_t max_actions, uint32_t max_approximations) {
  if (max_actions == 0 || max_approximations == 0 || max_approximations > kMaxApproximations)
    return Error::InvalidArgument;
  stride_ = max_approximations;
  const size_t points = size_t(max_actions) * stride_;
  hull_j_ = arena.allocate_array<uint8_t>(points);
  hull_n_ = arena.allocate_array<uint8_t>(max_actions);
  pos_ = arena.allocate_array<uint8_t>(max_actions);
  hull_c_ = arena.allocate_array<uint64_t>(points);
  hull_q_ = arena.allocate_array<float>(points);
  hull_r_ = arena.allocate_array<float>(points);
  if (!hull_j_ || !hull_n_ || !pos_ || !hull_c_ || !hull_q_ || !hull_r_) return Error::ArenaFull;
  // Lazy deletion leaves stale entries; when a heap fills it is rebuilt from the actions.
  if (Error e = down_.init(arena, size_t(max_actions) * 3); e != Error::Ok) return e;
  if (Error e = up_.init(arena, size_t(max_actions) * 3); e != Error::Ok) return e;
  capacity_ = max_actions;
  count_ = 0;
  return Error::Ok;
}

Error ResourceAllocator::begin(uint32_t action_count) {
  if (action_count > capacity_) return Error::ContainerFull;
  count_ = action_count;
  for (uint32_t k = 0; k < count_; ++k) hull_n_[k] = 0;
  return Error::Ok;
}

Error ResourceAllocator::set_action(uint32_t k, uint32_t first, uint32_t count, const uint64_t* cost,
                                    const float* quality) {
  if (k >= count_ || count == 0 || count > stride_ || first >= count || !cost || !quality)
    return Error::InvalidArgument;
  uint8_t* hj = hull_j_ + size_t(k) * stride_;
  uint64_t* hc = hull_c_ + size_t(k) * stride_;
  float* hq = hull_q_ + size_t(k) * stride_;
  float* hr = hull_r_ + size_t(k) * stride_;  // hr[p]: the ratio of the step p -> p + 1
  uint32_t n = 0;
  for (uint32_t j = first; j < count; ++j) {
    const uint64_t c = cost[j];
    const float q = quality[j];
    if (!std::isfinite(q)) {  // no order of steps with a NaN
      hull_n_[k] = 0;
      return Error::InvalidArgument;
    }
    if (n > 0 && c >= hc[n - 1]) continue;  // not cheaper: dominated by a finer point
    while (n > 0 && q > hq[n - 1]) --n;     // cheaper and better: the finer point is dominated
    // Upper concave hull: the loss per unit cost must grow strictly along the hull (the middle
    // of points in a line, to float precision, goes: an action's steps never tie).
    float r = n > 0 ? segment_ratio(hq[n - 1], q, hc[n - 1], c) : 0.0f;
    while (n >= 2 && hr[n - 2] >= r) {
      --n;
      r = segment_ratio(hq[n - 1], q, hc[n - 1], c);
    }
    if (n > 0) hr[n - 1] = r;
    hj[n] = uint8_t(j);
    hc[n] = c;
    hq[n] = q;
    ++n;
  }
  hull_n_[k] = uint8_t(n);
  return Error::Ok;
}

uint64_t ResourceAllocator::step_cost(uint32_t k, uint32_t p) const {
  const uint64_t* hc = hull_c_ + size_t(k) * stride_;
  return hc[p] - hc[p + 1];
}

double ResourceAllocator::step_loss(uint32_t k, uint32_t p) const {
  const float* hq = hull_q_ + size_t(k) * stride_;
  return double(hq[p]) - double(hq[p + 1]);
}

ResourceAllocator::Step ResourceAllocator::step(uint32_t k, uint32_t p) const {
  return Step{hull_r_[size_t(k) * stride_ + p], k, p};
}

// Lazy deletion leaves stale entries; a heap that fills is rebuilt with one entry per action.
void ResourceAllocator::push_down(uint32_t k) {  // k's next step, if it has one
  if (pos_[k] + 1u >= hull_n_[k]) return;
  if (down_.push(step(k, pos_[k])) == Error::Ok) return;
  down_.clear();
  for (uint32_t a = 0; a < count_; ++a)
    if (pos_[a] + 1u < hull_n_[a]) (void)down_.push(step(a, pos_[a]));
}

void ResourceAllocator::push_up(uint32_t k) {  // k's last applied step, if it has one
  if (pos_[k] == 0) return;
  if (up_.push(step(k, pos_[k] - 1u)) == Error::Ok) return;
  up_.clear();
  for (uint32_t a = 0; a < count_; ++a)
    if (pos_[a] > 0) (void)up_.push(step(a, pos_[a] - 1u));
}

void ResourceAllocator::apply(uint32_t k, uint64_t* cost, uint32_t* ops) {
  *cost -= step_cost(k, pos_[k]);
  ++pos_[k];
  ++*ops;
  push_down(k);
  push_up(k);
}

void ResourceAllocator::undo(uint32_t k, uint64_t* cost, uint32_t* ops) {
  --pos_[k];
  *cost += step_cost(k, pos_[k]);
  ++*ops;
  push_down(k);
  push_up(k);
}

bool ResourceAllocator::top_down(Step* s) {
  while (!down_.empty()) {
    const Step& t = down_.top();
    if (pos_[t.action] == t.pos) {
      *s = t;
      return true;
    }
    down_.pop();  // stale
  }
  return false;
}

bool ResourceAllocator::top_up(Step* s) {
  while (!up_.empty()) {
    const Step& t = up_.top();
    if (pos_[t.action] == t.pos + 1u) {
      *s = t;
      return true;
    }
    up_.pop();  // stale
  }
  return false;
}

Error ResourceAllocator::decide(uint64_t budget, const uint32_t* seed, uint32_t* choice,
                                AllocationResult* result) {
  if (!choice) return Error::InvalidArgument;
  for (uint32_t k = 0; k < count_; ++k)
    if (hull_n_[k] == 0) return Error::InvalidArgument;  // an action was not set
  // Seed: the hull point at or finer than the previous approximation.
  uint64_t cost = 0;
  down_.clear();
  up_.clear();
  for (uint32_t k = 0; k < count_; ++k) {
    const uint8_t* hj = hull_j_ + size_t(k) * stride_;
    uint32_t p = 0;
    if (seed)
      while (p + 1u < hull_n_[k] && hj[p + 1] <= seed[k]) ++p;
    pos_[k] = uint8_t(p);
    cost += hull_c_[size_t(k) * stride_ + p];
    if (p + 1u < hull_n_[k]) (void)down_.push_unordered(step(k, p));
    if (p > 0) (void)up_.push_unordered(step(k, p - 1));
  }
  down_.make_heap();
  up_.make_heap();
  uint32_t ops = 0;
  Step d{}, u{};
  bool fits = true;
  // 1. Fit: drop the steps that lose least per unit cost.
  while (cost > budget) {
    if (!top_down(&d)) {
      fits = false;
      break;
    }
    apply(d.action, &cost, &ops);
  }
  if (fits) {
    // 2. Make the applied steps a prefix of the greedy's order: while an applied step comes
    // after an unapplied one, take it back and fit again with the cheaper losses.
    while (top_up(&u) && top_down(&d) && before(d, u)) {
      undo(u.action, &cost, &ops);
      while (cost > budget && top_down(&d)) apply(d.action, &cost, &ops);
    }
    // 3. The shortest such prefix: take back the last steps while they fit.
    while (top_up(&u) && cost + step_cost(u.action, u.pos) <= budget) undo(u.action, &cost, &ops);
  }
  double q = 0;
  for (uint32_t k = 0; k < count_; ++k) {
    choice[k] = hull_j_[size_t(k) * stride_ + pos_[k]];
    q += double(hull_q_[size_t(k) * stride_ + pos_[k]]);
  }
  AllocationResult r;
  r.quality = q;
  r.cost = cost;
  r.heap_ops = ops;
  r.fits = fits;
  // Certificate: t* is the last step of the prefix; the LP takes the fraction θ of it that
  // brings the cost to exactly the budget.
  if (fits && top_up(&u)) {
    const double dc = double(step_cost(u.action, u.pos));
    const double over = double(cost) + dc - double(budget);  // > 0 by step 3
    const double theta = over / dc;
    r.gap_bound = step_loss(u.action, u.pos) * (1.0 - theta);
    if (r.gap_bound < 0) r.gap_bound = 0;
  }
  if (result) *result = r;
  return fits ? Error::Ok : Error::BudgetExceeded;
}

}  // namespace triage
