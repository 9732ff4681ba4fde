// The observed-order rule of the convergence studies (sim/validation/convergence.h): the order and Richardson limit
// of an exact power law, and the refusals — differences inside the ensemble's scatter, and non-monotone ones.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/validation/convergence.h"

using namespace mpsfx::validation;

namespace {
// q(h) = 1 + 0.3 h^2 at h = 1, 1/sqrt 2, 1/2: order 2, limit 1.
constexpr double kQ[3] = {1.3, 1.15, 1.075};
}  // namespace

TEST(ObservedOrder, RecoversThePowerLawAndItsLimit) {
  const ObservedOrder o = observed_order(kQ, {0.0, 0.0, 0.0}, std::sqrt(2.0));
  ASSERT_TRUE(o.valid) << o.why;
  EXPECT_NEAR(o.p, 2.0, 1e-9);
  EXPECT_NEAR(o.extrapolated, 1.0, 1e-9);
  // Standard errors well inside the differences (0.075 and 0.15) change nothing.
  const ObservedOrder s = observed_order(kQ, {0.01, 0.01, 0.01}, std::sqrt(2.0));
  ASSERT_TRUE(s.valid) << s.why;
  EXPECT_NEAR(s.p, 2.0, 1e-9);
}

TEST(ObservedOrder, DifferencesWithinTwiceTheirStandardErrorAreScatter) {
  // The last difference, 0.075, against a standard error of hypot(0.03, 0.03) = 0.042: inside twice it.
  const ObservedOrder o = observed_order(kQ, {0.03, 0.03, 0.03}, std::sqrt(2.0));
  EXPECT_FALSE(o.valid);
  EXPECT_NE(o.why.find("scatter"), std::string::npos) << o.why;
}

TEST(ObservedOrder, NonMonotoneOrGrowingDifferencesGiveNoOrder) {
  EXPECT_FALSE(observed_order({1.3, 1.15, 1.2}, {0.0, 0.0, 0.0}, std::sqrt(2.0)).valid);  // turns back
  const ObservedOrder z = observed_order({1.3, 1.15, 1.15}, {0.0, 0.0, 0.0}, std::sqrt(2.0));  // exact, no change
  EXPECT_FALSE(z.valid);
  EXPECT_NE(z.why.find("not monotone"), std::string::npos) << z.why;
  const ObservedOrder g = observed_order({1.3, 1.25, 1.1}, {0.0, 0.0, 0.0}, std::sqrt(2.0));  // grows
  EXPECT_FALSE(g.valid);
  EXPECT_NE(g.why.find("not monotone and shrinking"), std::string::npos) << g.why;
}

TEST(ObservedOrder, MeanAndStandardErrorOfTheMean) {
  const auto [m, se] = mean_and_standard_error({1.0, 2.0, 3.0, 4.0});
  EXPECT_DOUBLE_EQ(m, 2.5);
  EXPECT_NEAR(se, std::sqrt(5.0 / 3.0) / 2.0, 1e-15);  // sample sd sqrt(5/3), over sqrt(4)
  EXPECT_EQ(mean_and_standard_error({7.0}).second, 0.0);
}
