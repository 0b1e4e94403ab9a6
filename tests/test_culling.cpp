// Hierarchical frustum culling: the BVH query returns exactly the objects whose boxes
// intersect the frustum (the same conservative box test as brute force), never fewer.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include <glm/gtc/matrix_transform.hpp>

#include "support/alloc_counter.h"
#include "triage/culling.h"

using namespace triage;

TEST(Culling, FrustumPlanesFromAProjection) {
  const glm::mat4 vp = glm::perspective(glm::radians(60.0f), 1.0f, 0.1f, 100.0f) *
                       glm::lookAt(glm::vec3(0, 0, 0), glm::vec3(0, 0, -1), glm::vec3(0, 1, 0));
  const Frustum f = Frustum::from_matrix(vp);
  auto box = [](glm::vec3 c, float r) {
    Aabb b;
    b.add(c - glm::vec3(r));
    b.add(c + glm::vec3(r));
    return b;
  };
  EXPECT_TRUE(f.intersects(box({0, 0, -10}, 1)));
  EXPECT_FALSE(f.intersects(box({0, 0, 10}, 1))) << "behind the camera";
  EXPECT_FALSE(f.intersects(box({0, 0, -200}, 1))) << "beyond the far plane";
  EXPECT_FALSE(f.intersects(box({50, 0, -10}, 1))) << "off to the right";
  EXPECT_TRUE(f.intersects(box({6.5f, 0, -10}, 1))) << "straddling the right plane";
}

TEST(Culling, BvhMatchesBruteForceOnRandomScenes) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> pos(-50, 50), size(0.1f, 5), ang(0, 6.283f);
  for (int scene = 0; scene < 20; ++scene) {
    const uint32_t n = 1 + rng() % 300;
    std::vector<Aabb> boxes(n);
    for (Aabb& b : boxes) {
      const glm::vec3 c(pos(rng), pos(rng) * 0.2f, pos(rng));
      b.add(c - glm::vec3(size(rng)));
      b.add(c + glm::vec3(size(rng)));
    }
    std::vector<BvhNode> nodes(ObjectBvh::node_capacity(n));
    std::vector<uint32_t> order(n), out(n);
    ObjectBvh bvh;
    bvh.build(boxes.data(), n, nodes.data(), order.data());
    for (int cam = 0; cam < 20; ++cam) {
      const glm::vec3 eye(pos(rng), 1.7f, pos(rng));
      const float a = ang(rng);
      const glm::mat4 vp = glm::perspective(glm::radians(60.0f), 4.0f / 3.0f, 0.1f, 60.0f) *
                           glm::lookAt(eye, eye + glm::vec3(std::cos(a), 0, std::sin(a)), glm::vec3(0, 1, 0));
      const Frustum f = Frustum::from_matrix(vp);
      test::AllocCounter::start();
      const uint32_t k = bvh.query(f, out.data());
      ASSERT_EQ(test::AllocCounter::stop(), 0u) << "a query allocates nothing";
      std::vector<uint32_t> got(out.begin(), out.begin() + k), want;
      for (uint32_t i = 0; i < n; ++i)
        if (f.intersects(boxes[i])) want.push_back(i);
      std::sort(got.begin(), got.end());
      ASSERT_EQ(got, want) << "scene " << scene << " camera " << cam;
    }
  }
}
