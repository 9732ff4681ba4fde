// Nested dielectrics: which surfaces are interfaces and with which index ratio.
#include <gtest/gtest.h>

#include "render/media.h"

using namespace mpsfx::render;

namespace {
struct World {
  std::vector<Material> mats;
  int water, air, glass;
  World() {
    mats = {material_preset("water"), material_preset("air"), material_preset("glass")};
    water = 0;
    air = 1;
    glass = 2;
  }
};
}  // namespace

TEST(NestedDielectrics, AirBubbleInWaterUsesTheirIndexRatio) {
  const World w;
  Media m;
  Crossing x = classify_dielectric(w.mats, m, w.water, true);
  EXPECT_FALSE(x.pass_through);
  EXPECT_FLOAT_EQ(x.eta, 1.333f);  // from outside air (n = 1)
  m.push(w.water);
  x = classify_dielectric(w.mats, m, w.air, true);  // entering a bubble inside the water
  EXPECT_FALSE(x.pass_through);
  EXPECT_NEAR(x.eta, 1.000293f / 1.333f, 1e-6f);
  m.push(w.air);
  x = classify_dielectric(w.mats, m, w.air, false);  // leaving the bubble, back into water
  EXPECT_NEAR(x.eta, 1.000293f / 1.333f, 1e-6f);
  // Inside the bubble, the water surface that overlaps it (if the water mesh has none carved out) is no interface.
  x = classify_dielectric(w.mats, m, w.water, false);
  EXPECT_TRUE(x.pass_through);
}

TEST(NestedDielectrics, GlassOwnsItsOverlapWithWater) {
  const World w;
  Media m;
  m.push(w.glass);
  EXPECT_TRUE(classify_dielectric(w.mats, m, w.water, true).pass_through);  // water face inside the glass wall
  m.push(w.water);
  EXPECT_EQ(m.top(w.mats), w.glass);
  const Crossing x = classify_dielectric(w.mats, m, w.glass, false);  // leaving the glass into the water
  EXPECT_FALSE(x.pass_through);
  EXPECT_NEAR(x.eta, 1.5f / 1.333f, 1e-6f);
  m.remove(w.glass);
  EXPECT_EQ(m.top(w.mats), w.water);
}

TEST(NestedDielectrics, EqualPriorityLatestWins) {
  World w;
  w.mats.push_back(material_preset("water"));  // a second liquid of the same priority
  Media m;
  m.push(w.water);
  m.push(3);
  EXPECT_EQ(m.top(w.mats), 3);
  EXPECT_EQ(m.top(w.mats, 3), w.water);
  EXPECT_FALSE(m.contains(w.glass));
  for (int i = 0; i < 6; ++i) EXPECT_TRUE(m.push(w.air));
  EXPECT_FALSE(m.push(w.air));  // bounded
}
