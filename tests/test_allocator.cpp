// The resource allocator (METHOD.md §1): greedy over concave hulls, the optimality
// certificate checked against an exact dynamic programme, incremental decisions.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "support/watchdog.h"
#include "triage/allocator.h"

using namespace triage;

namespace {

struct Instance {
  std::vector<uint32_t> first, count;
  std::vector<std::vector<uint64_t>> cost;
  std::vector<std::vector<float>> quality;
};

// Costs strictly decreasing with j (like sub-pyramids), qualities <= 0, non-increasing
// with random concavity (not necessarily concave: the hull must handle it).
Instance random_instance(std::mt19937& rng, uint32_t actions, uint32_t max_approx) {
  Instance in;
  std::uniform_int_distribution<uint32_t> napprox(1, max_approx);
  std::uniform_int_distribution<uint64_t> dc(1, 9);
  std::uniform_real_distribution<float> dq(0.0f, 1.0f);
  std::bernoulli_distribution zero(0.2);
  for (uint32_t k = 0; k < actions; ++k) {
    const uint32_t n = napprox(rng);
    std::vector<uint64_t> c(n);
    std::vector<float> q(n);
    c[n - 1] = dc(rng);
    for (int j = int(n) - 2; j >= 0; --j) c[size_t(j)] = c[size_t(j) + 1] + dc(rng);
    q[0] = 0;
    for (uint32_t j = 1; j < n; ++j) q[j] = q[j - 1] - (zero(rng) ? 0.0f : dq(rng));
    in.first.push_back(std::uniform_int_distribution<uint32_t>(0, n - 1)(rng) / 2);
    in.count.push_back(n);
    in.cost.push_back(c);
    in.quality.push_back(q);
  }
  return in;
}

// Whether the hull of the allocator before stop 47 had an action's later step before its
// earlier one: it compared products of float-rounded quality differences and ordered the steps
// by the float of the exact ratio.
bool old_hull_had_its_steps_out_of_order(const std::vector<uint64_t>& c, const std::vector<float>& q) {
  std::vector<uint64_t> hc;
  std::vector<float> hq;
  for (size_t j = 0; j < c.size(); ++j) {
    if (!hc.empty() && c[j] >= hc.back()) continue;
    while (!hc.empty() && q[j] > hq.back()) {
      hc.pop_back();
      hq.pop_back();
    }
    while (hc.size() >= 2 && double(hq[hq.size() - 2] - hq.back()) * double(hc.back() - c[j]) >=
                                 double(hq.back() - q[j]) * double(hc[hc.size() - 2] - hc.back())) {
      hc.pop_back();
      hq.pop_back();
    }
    hc.push_back(c[j]);
    hq.push_back(q[j]);
  }
  auto ratio = [&](size_t p) {
    return float((double(hq[p]) - double(hq[p + 1])) / double(hc[p] - hc[p + 1]));
  };
  for (size_t p = 0; p + 2 < hc.size(); ++p)
    if (ratio(p + 1) < ratio(p)) return true;
  return false;
}

// Exact optimum by dynamic programming over the budget (multiple-choice knapsack).
double exact_optimum(const Instance& in, uint64_t budget) {
  const double ninf = -std::numeric_limits<double>::infinity();
  std::vector<double> best(budget + 1, 0.0);
  for (size_t k = 0; k < in.count.size(); ++k) {
    std::vector<double> next(budget + 1, ninf);
    for (uint64_t b = 0; b <= budget; ++b)
      for (uint32_t j = in.first[k]; j < in.count[k]; ++j)
        if (in.cost[k][j] <= b && best[b - in.cost[k][j]] != ninf)
          next[b] = std::max(next[b], best[b - in.cost[k][j]] + double(in.quality[k][j]));
    best = next;
  }
  return best[budget];
}

struct Fixture {
  std::vector<uint8_t> memory = std::vector<uint8_t>(1 << 20);
  LinearArena arena;
  ResourceAllocator alloc;
  explicit Fixture(uint32_t actions) {
    arena.reset_memory(memory.data(), memory.size());
    EXPECT_EQ(alloc.init(arena, actions), Error::Ok);
  }
  Error decide(const Instance& in, uint64_t budget, const uint32_t* seed, std::vector<uint32_t>& choice,
               AllocationResult& r) {
    EXPECT_EQ(alloc.begin(uint32_t(in.count.size())), Error::Ok);
    for (uint32_t k = 0; k < in.count.size(); ++k)
      EXPECT_EQ(alloc.set_action(k, in.first[k], in.count[k], in.cost[k].data(), in.quality[k].data()),
                Error::Ok);
    choice.assign(in.count.size(), 0);
    return alloc.decide(budget, seed, choice.data(), &r);
  }
};

}  // namespace

TEST(Allocator, WithinItsGapBoundOfTheExactOptimumOnRandomInstances) {
  std::mt19937 rng(7);
  Fixture f(8);
  int tight = 0, exact = 0;
  double worst_ratio_of_bound = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const Instance in = random_instance(rng, std::uniform_int_distribution<uint32_t>(1, 8)(rng), 6);
    uint64_t lo = 0, hi = 0;
    for (size_t k = 0; k < in.count.size(); ++k) {
      lo += in.cost[k].back();
      hi += in.cost[k][in.first[k]];
    }
    const uint64_t budget = std::uniform_int_distribution<uint64_t>(lo, hi)(rng);
    std::vector<uint32_t> choice;
    AllocationResult r;
    ASSERT_EQ(f.decide(in, budget, nullptr, choice, r), Error::Ok);
    // The decision is what it says: its cost and quality, within the budget.
    uint64_t c = 0;
    double q = 0;
    for (size_t k = 0; k < in.count.size(); ++k) {
      ASSERT_GE(choice[k], in.first[k]);
      ASSERT_LT(choice[k], in.count[k]);
      c += in.cost[k][choice[k]];
      q += in.quality[k][choice[k]];
    }
    ASSERT_EQ(c, r.cost);
    ASSERT_NEAR(q, r.quality, 1e-4);
    ASSERT_LE(c, budget);
    const double opt = exact_optimum(in, budget);
    ASSERT_LE(r.quality, opt + 1e-4);
    ASSERT_LE(opt - r.quality, r.gap_bound + 1e-4) << "trial " << trial;
    ASSERT_GE(r.gap_bound, 0.0);
    if (opt - r.quality < 1e-6) ++exact;
    if (r.gap_bound > 1e-6) {
      ++tight;
      worst_ratio_of_bound = std::max(worst_ratio_of_bound, (opt - r.quality) / r.gap_bound);
    }
  }
  // The bound is informative: most decisions are optimal, and it is approached.
  EXPECT_GT(exact, 2000);
  EXPECT_GT(tight, 100);
  EXPECT_GT(worst_ratio_of_bound, 0.5);
}

TEST(Allocator, SeededDecisionEqualsTheDecisionFromTheGoldStandard) {
  std::mt19937 rng(11);
  Fixture f(40);
  for (int trial = 0; trial < 500; ++trial) {
    const Instance in = random_instance(rng, 40, 12);
    uint64_t lo = 0, hi = 0;
    for (size_t k = 0; k < in.count.size(); ++k) {
      lo += in.cost[k].back();
      hi += in.cost[k][in.first[k]];
    }
    const uint64_t budget = std::uniform_int_distribution<uint64_t>(lo, hi)(rng);
    std::vector<uint32_t> cold, warm, seed(in.count.size());
    for (size_t k = 0; k < seed.size(); ++k) seed[k] = std::uniform_int_distribution<uint32_t>(0, 15)(rng);
    AllocationResult rc, rw;
    ASSERT_EQ(f.decide(in, budget, nullptr, cold, rc), Error::Ok);
    ASSERT_EQ(f.decide(in, budget, seed.data(), warm, rw), Error::Ok);
    ASSERT_EQ(cold, warm) << "trial " << trial;
    ASSERT_EQ(rc.cost, rw.cost);
    ASSERT_DOUBLE_EQ(rc.gap_bound, rw.gap_bound);
    // Re-deciding from its own decision is (nearly) free.
    AllocationResult again;
    std::vector<uint32_t> same;
    ASSERT_EQ(f.decide(in, budget, cold.data(), same, again), Error::Ok);
    ASSERT_EQ(same, cold);
    ASSERT_LE(again.heap_ops, 2u);
  }
}

TEST(Allocator, ZeroLossStepsGoFirstAndTheBestStaysWhenItFits) {
  // Action 0 loses nothing down to its coarsest (an invisible texture); action 1 loses.
  Instance in;
  in.first = {0, 0};
  in.count = {3, 3};
  in.cost = {{100, 40, 10}, {100, 40, 10}};
  in.quality = {{0, 0, 0}, {0, -1, -5}};
  Fixture f(2);
  std::vector<uint32_t> choice;
  AllocationResult r;
  ASSERT_EQ(f.decide(in, 200, nullptr, choice, r), Error::Ok);  // everything fits: gold
  EXPECT_EQ(choice, (std::vector<uint32_t>{0, 0}));
  EXPECT_EQ(r.gap_bound, 0.0);
  ASSERT_EQ(f.decide(in, 110, nullptr, choice, r), Error::Ok);  // the invisible one gives way
  EXPECT_EQ(choice, (std::vector<uint32_t>{2, 0}));
  EXPECT_EQ(r.quality, 0.0);
  ASSERT_EQ(f.decide(in, 60, nullptr, choice, r), Error::Ok);  // then the visible one
  EXPECT_EQ(choice, (std::vector<uint32_t>{2, 1}));
  EXPECT_FLOAT_EQ(float(r.quality), -1.0f);
  // LP: the step 100 -> 40 (loss 1 over 60) taken fractionally to exactly fit 60 is 50/60.
  EXPECT_NEAR(r.gap_bound, 1.0 * (1.0 - 50.0 / 60.0), 1e-6);
}

TEST(Allocator, DominatedApproximationsAreNeverChosen) {
  // j = 1 costs more than j = 0 and j = 2 is better than j = 1 for less: neither 1 is useful.
  Instance in;
  in.first = {0};
  in.count = {4};
  in.cost = {{50, 60, 30, 5}};
  in.quality = {{0, -3, -1, -9}};
  Fixture f(1);
  std::vector<uint32_t> choice;
  AllocationResult r;
  for (uint64_t b = 5; b <= 60; ++b) {
    ASSERT_EQ(f.decide(in, b, nullptr, choice, r), Error::Ok);
    EXPECT_NE(choice[0], 1u);
    EXPECT_EQ(choice[0], b >= 50 ? 0u : b >= 30 ? 2u : 3u);
  }
}

TEST(Allocator, ImpossibleBudgetIsNamedAndLeavesEverythingAtItsCoarsest) {
  Instance in;
  in.first = {0, 1};
  in.count = {2, 3};
  in.cost = {{10, 4}, {20, 9, 3}};
  in.quality = {{0, -1}, {0, -1, -2}};
  Fixture f(2);
  std::vector<uint32_t> choice;
  AllocationResult r;
  EXPECT_EQ(f.decide(in, 6, nullptr, choice, r), Error::BudgetExceeded);
  EXPECT_FALSE(r.fits);
  EXPECT_EQ(choice, (std::vector<uint32_t>{1, 2}));
  // Caller mistakes are named.
  EXPECT_EQ(f.alloc.begin(3), Error::ContainerFull);
  ASSERT_EQ(f.alloc.begin(1), Error::Ok);
  const uint64_t c[2] = {2, 1};
  const float q[2] = {0, -1};
  EXPECT_EQ(f.alloc.set_action(0, 2, 2, c, q), Error::InvalidArgument);
  EXPECT_EQ(f.alloc.set_action(0, 0, 17, c, q), Error::InvalidArgument);
  uint32_t one = 0;
  EXPECT_EQ(f.alloc.decide(10, nullptr, &one, nullptr), Error::InvalidArgument);  // action 0 unset
  const float nan_q[2] = {0, std::numeric_limits<float>::quiet_NaN()};
  const float inf_q[2] = {0, -std::numeric_limits<float>::infinity()};
  EXPECT_EQ(f.alloc.set_action(0, 0, 2, c, nan_q), Error::InvalidArgument);
  EXPECT_EQ(f.alloc.set_action(0, 0, 2, c, inf_q), Error::InvalidArgument);
}

// Steps that lose at nearly the same rate: the points of a texture whose quality falls
// almost in a line with its bytes. Rounded to float, the differences of such qualities put
// the middle point above the chord while the exact ratios put it below; a hull that kept it on
// the first reading and ordered its steps by the second had the later step first, and with the
// budget between the two points' costs the decision took the step back and applied it again
// without end (the soak hung in it on CI). A watchdog turns a hang into a failure with stacks.
TEST(Allocator, DecidesWhereNeighbouringStepsLoseAtNearlyTheSameRate) {
  test::Watchdog watchdog("allocator near-collinear", 30);
  // One such action (found by a search of the old hull's arithmetic), every budget.
  {
    Instance in;
    in.first = {0};
    in.count = {3};
    in.cost = {{36, 27, 13}};
    in.quality = {{-3.66165805e-05f, -2.75354028f, -7.03676796f}};
    Fixture f(1);
    std::vector<uint32_t> choice;
    AllocationResult r;
    for (uint64_t b = 13; b <= 40; ++b) {
      watchdog.tick(b);
      ASSERT_EQ(f.decide(in, b, nullptr, choice, r), Error::Ok) << "budget " << b;
      // The middle point is 5e-8 of its ratio from the chord: on the hull or off it by the
      // rounding of the ratios, and what it would save within the certificate either way.
      if (b >= 36 || b < 27) {
        EXPECT_EQ(choice[0], b >= 36 ? 0u : 2u) << "budget " << b;
      }
      EXPECT_LE(r.cost, b);
      EXPECT_LE(exact_optimum(in, b) - r.quality, r.gap_bound + 1e-6) << "budget " << b;
    }
  }
  // Random actions of such points, against the exact optimum, from no seed and from a random one.
  std::mt19937 rng(23);
  Fixture f(6);
  int out_of_order = 0;  // instances the old hull would have ordered wrongly
  for (int trial = 0; trial < 4000; ++trial) {
    watchdog.tick(uint64_t(trial) + 100);
    Instance in;
    const uint32_t actions = std::uniform_int_distribution<uint32_t>(1, 6)(rng);
    uint64_t lo = 0, hi = 0;
    for (uint32_t k = 0; k < actions; ++k) {
      const uint32_t n = std::uniform_int_distribution<uint32_t>(2, 6)(rng);
      std::vector<uint64_t> c(n);
      std::vector<float> q(n);
      c[n - 1] = std::uniform_int_distribution<uint64_t>(1, 20)(rng);
      for (int j = int(n) - 2; j >= 0; --j)
        c[size_t(j)] = c[size_t(j) + 1] + std::uniform_int_distribution<uint64_t>(1, 20)(rng);
      const float slope = std::uniform_real_distribution<float>(0.01f, 100.0f)(rng);
      q[0] = -std::uniform_real_distribution<float>(0.0f, 1e-3f)(rng);
      for (uint32_t j = 1; j < n; ++j)  // the line, off it by a few float steps
        q[j] = q[j - 1] - slope * float(c[j - 1] - c[j]) *
                              (1.0f + float(std::uniform_int_distribution<int>(-2, 2)(rng)) * 6e-8f);
      if (old_hull_had_its_steps_out_of_order(c, q)) ++out_of_order;
      in.first.push_back(0);
      in.count.push_back(n);
      in.cost.push_back(c);
      in.quality.push_back(q);
      lo += c[n - 1];
      hi += c[0];
    }
    const uint64_t budget = std::uniform_int_distribution<uint64_t>(lo, hi)(rng);
    std::vector<uint32_t> choice;
    AllocationResult r;
    ASSERT_EQ(f.decide(in, budget, nullptr, choice, r), Error::Ok) << "trial " << trial;
    ASSERT_LE(r.cost, budget);
    const double opt = exact_optimum(in, budget);
    ASSERT_LE(opt - r.quality, r.gap_bound + 1e-3 * std::max(1.0, -opt)) << "trial " << trial;
    // The repair from any seed (where the loop was) reaches the same decision.
    std::vector<uint32_t> seed(in.count.size()), again;
    for (size_t k = 0; k < seed.size(); ++k)
      seed[k] = std::uniform_int_distribution<uint32_t>(0, in.count[k] - 1)(rng);
    AllocationResult rs;
    ASSERT_EQ(f.decide(in, budget, seed.data(), again, rs), Error::Ok) << "trial " << trial;
    ASSERT_EQ(again, choice) << "trial " << trial;
  }
  // The instances hold the case: actions whose steps the old hull had out of order.
  EXPECT_GT(out_of_order, 20);
  std::printf("[near-collinear] %d of 4000 instances had an action the old hull ordered wrongly\n",
              out_of_order);
}
