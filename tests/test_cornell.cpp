// The built-in cornell scene at full size (about 40 000 elements): its own test program,
// labelled `slow`, so that sanitizer builds (10-50x slower) can leave it to the release run.
#include <gtest/gtest.h>

#include <string>

#include "triage/content/elevation.h"
#include "triage/content/scene_cook.h"
#include "triage/content/simplify.h"
#include "triage/platform/threads.h"

using namespace triage;
using namespace triage::content;
using radiosity::Element;

// The built-in cornell scene (the real Cornell box from ../shared/content with a textured
// wall and a carpet): about 40 000 elements, simplified to 10 000 with each criterion.
TEST(CornellScene, FortyThousandElementsSimplifyToTenThousand) {
  content::SceneSource src;
  std::string detail;
  const Error e = content::build_cornell(TRIAGE_SHARED_CONTENT_DIR, src, &detail);
  if (e == Error::FileNotFound)
    GTEST_SKIP() << "no Cornell box at " << TRIAGE_SHARED_CONTENT_DIR << ": " << detail;
  ASSERT_EQ(e, Error::Ok) << detail;
  std::vector<std::vector<GreyImage>> elev;  // level 0 only: the band masking stops there
  for (const auto& t : src.textures) elev.push_back({elevation_map(luminance_image(t.image))});
  content::RadiosityCook params;
  EXPECT_EQ(src.bf_epsilon, content::kCornellEpsilon) << "the scene carries its own refinement";
  params.solver.bf_epsilon = src.bf_epsilon;  // as triage-cook builtin:cornell takes it
  params.solver.parallel = platform::parallel_for();
  params.elements = 10000;
  content::CookedRadiosity r;
  ASSERT_EQ(content::cook_radiosity(src, elev, params, r, &detail), Error::Ok) << detail;
  EXPECT_GT(r.leaf_count, 35000u);
  EXPECT_LT(r.leaf_count, 45000u);
  for (int crit = 0; crit < 2; ++crit) {
    const size_t k = simplify::collapses_for(r.leaf_count, 10000);
    const std::vector<uint32_t> shown = simplify::displayed_elements(r.elements, r.order[crit], k);
    EXPECT_LE(shown.size(), 10000u);
    EXPECT_GT(shown.size(), 9997u);
  }
  // Threshold: a prefix of the photometric order.
  const size_t kt = simplify::collapses_for_threshold(r.keys[0], 0.05f);
  EXPECT_GT(kt, 0u);
  EXPECT_LT(kt, r.order[0].size());
  // Perceptual: the bare ceiling, whose lamp gradient nothing hides, keeps a larger share of its
  // elements than the textured floor and wall (measured: 1 111 of 1 252 against about 30 %).
  const std::vector<uint32_t> perc =
      simplify::displayed_elements(r.elements, r.order[1], simplify::collapses_for(r.leaf_count, 10000));
  auto share = [&](const std::vector<uint32_t>& shown, const char* object) {
    uint32_t obj = 0;
    while (obj < r.objects.size() && r.objects[obj] != object) ++obj;
    size_t kept = 0, full = 0;
    for (uint32_t i : shown) kept += r.polygons[r.elements[i].polygon].object == obj;
    for (const Element& el : r.elements) full += el.leaf() && r.polygons[el.polygon].object == obj;
    return double(kept) / double(full);
  };
  EXPECT_LT(share(perc, "floor"), share(perc, "ceiling"));
  EXPECT_LT(share(perc, "backWall"), share(perc, "ceiling"));
}
