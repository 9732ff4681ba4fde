// LDR-FLIP against its defining properties (Andersson et al. 2020): zero for identical images, symmetry, errors in
// [0, 1], the maximum 1 exactly for the most different colour pair (green/blue) in flat regions, the closed form of
// the colour term for flat black/white, monotonicity in a colour difference, and the viewing-distance behaviour
// of the contrast sensitivity filters.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "render/flip.h"

using namespace mpsfx::render;

namespace {

DisplayImage flat(int w, int h, float r, float g, float b) {
  DisplayImage img;
  img.width = w;
  img.height = h;
  img.rgb.resize(static_cast<std::size_t>(w) * h * 3);
  for (std::size_t i = 0; i < img.rgb.size(); i += 3) {
    img.rgb[i] = r;
    img.rgb[i + 1] = g;
    img.rgb[i + 2] = b;
  }
  return img;
}

DisplayImage noise(int w, int h, unsigned seed) {
  DisplayImage img = flat(w, h, 0, 0, 0);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (float& v : img.rgb) v = u(rng);
  return img;
}

DisplayImage checker(int w, int h, int square, float a, float b) {
  DisplayImage img = flat(w, h, 0, 0, 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float v = ((x / square + y / square) % 2) ? a : b;
      for (int c = 0; c < 3; ++c) img.rgb[(static_cast<std::size_t>(y) * w + x) * 3 + c] = v;
    }
  return img;
}

// Independent CIELAB of a linear sRGB colour, from the IEC 61966-2-1 matrix as published (4 decimals) and D65.
void lab_reference(double r, double g, double b, double lab[3]) {
  const double X = 0.4124 * r + 0.3576 * g + 0.1805 * b, Y = 0.2126 * r + 0.7152 * g + 0.0722 * b,
               Z = 0.0193 * r + 0.1192 * g + 0.9505 * b;
  auto f = [](double t) { return t > std::pow(6.0 / 29.0, 3) ? std::cbrt(t) : t / (3 * std::pow(6.0 / 29.0, 2)) + 4.0 / 29.0; };
  const double fx = f(X / 0.9505), fy = f(Y / 1.0), fz = f(Z / 1.089);
  lab[0] = 116 * fy - 16;
  lab[1] = 500 * (fx - fy);
  lab[2] = 200 * (fy - fz);
}

}  // namespace

TEST(Flip, IdenticalImagesGiveZeroEverywhere) {
  const DisplayImage a = noise(48, 40, 1);
  const FlipMap m = ldr_flip(a, a);
  ASSERT_EQ(m.error.size(), 48u * 40u);
  EXPECT_EQ(m.max(), 0.0);
}

TEST(Flip, IsSymmetricAndInUnitRange) {
  const DisplayImage a = noise(40, 32, 2), b = noise(40, 32, 3);
  const FlipMap ab = ldr_flip(a, b), ba = ldr_flip(b, a);
  for (std::size_t i = 0; i < ab.error.size(); ++i) {
    EXPECT_NEAR(ab.error[i], ba.error[i], 1e-6);
    EXPECT_GE(ab.error[i], 0.0f);
    EXPECT_LE(ab.error[i], 1.0f);
  }
  EXPECT_GT(ab.mean(), 0.2);  // unrelated noise images differ a lot
}

TEST(Flip, GreenAgainstBlueIsTheMaximumError) {
  // cmax is defined by this pair; in flat regions the feature term is 0, so the error is exactly 1.
  const FlipMap m = ldr_flip(flat(40, 40, 0, 1, 0), flat(40, 40, 0, 0, 1));
  for (float e : m.error) EXPECT_NEAR(e, 1.0f, 1e-4f);
}

TEST(Flip, HuntAdjustedMaximumDistanceMatchesIndependentLab) {
  double g[3], b[3];
  lab_reference(0, 1, 0, g);
  lab_reference(0, 0, 1, b);
  // Hunt adjustment: a, b scaled by L/100; HyAB = |dL| + |d(ab)|.
  const double ga = 0.01 * g[0] * g[1], gb = 0.01 * g[0] * g[2], ba = 0.01 * b[0] * b[1], bb = 0.01 * b[0] * b[2];
  const double expected = std::abs(g[0] - b[0]) + std::hypot(ga - ba, gb - bb);
  EXPECT_NEAR(flip_detail::hunt_hyab_max(), expected, 2e-3 * expected);
}

TEST(Flip, FlatBlackAgainstWhiteFollowsTheColourTermClosedForm) {
  // L* 0 against 100 with a* = b* = 0: HyAB = 100; the error is the redistributed 100^0.7.
  const double cmax = std::pow(flip_detail::hunt_hyab_max(), 0.7), pccmax = 0.4 * cmax, dc = std::pow(100.0, 0.7);
  const double expected = dc < pccmax ? 0.95 / pccmax * dc : 0.95 + (dc - pccmax) / (cmax - pccmax) * 0.05;
  const FlipMap m = ldr_flip(flat(32, 32, 0, 0, 0), flat(32, 32, 1, 1, 1));
  for (float e : m.error) EXPECT_NEAR(e, expected, 1e-4);
}

TEST(Flip, GrowsWithTheColourDifference) {
  const DisplayImage ref = flat(24, 24, 0.5f, 0.4f, 0.3f);
  double last = -1.0;
  for (float d : {0.0f, 0.01f, 0.03f, 0.1f, 0.3f}) {
    const double e = ldr_flip(ref, flat(24, 24, 0.5f + d, 0.4f, 0.3f)).mean();
    EXPECT_GT(e, last) << "shift " << d;
    last = e;
  }
}

TEST(Flip, FineDetailMattersLessFromFurtherAway) {
  // A one-pixel black/white checkerboard against its mean grey: the contrast sensitivity filters remove such a
  // pattern at 67 pixels per degree (33 cycles/degree), but not when the observer is close (few pixels per degree).
  // A coarse checkerboard stays visible at 67 ppd.
  const float grey = 0.7353569f;  // sRGB code of linear 0.5
  const DisplayImage fine = checker(64, 64, 1, 0.0f, 1.0f), coarse = checker(64, 64, 16, 0.0f, 1.0f);
  const DisplayImage g = flat(64, 64, grey, grey, grey);
  const double far_fine = ldr_flip(fine, g).mean(), near_fine = ldr_flip(fine, g, 8.0).mean();
  const double far_coarse = ldr_flip(coarse, g).mean();
  EXPECT_LT(far_fine, 0.5 * far_coarse);
  EXPECT_LT(far_fine, 0.5 * near_fine);
}

TEST(Flip, CsfKernelsSumToOne) {
  for (int ch = 0; ch < 3; ++ch) {
    double total = 0.0;
    for (const auto& t : flip_detail::csf_kernel(ch, flip_pixels_per_degree())) {
      double s = 0.0;
      for (float v : t.g) s += v;
      total += t.weight * s * s;
    }
    EXPECT_NEAR(total, 1.0, 1e-5) << "channel " << ch;
  }
}

TEST(Flip, SeparableFilterEqualsDirectTwoDimensionalConvolution) {
  // The blue-yellow CSF has two Gaussian terms: check the separated sum against the 2D kernel summed directly,
  // with clamp-to-edge borders, on a random image.
  const int w = 37, h = 29;
  std::vector<float> img(w * h);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-50.0f, 50.0f);
  for (float& v : img) v = u(rng);
  const auto terms = flip_detail::csf_kernel(2, flip_pixels_per_degree());
  ASSERT_EQ(terms.size(), 2u);
  std::vector<float> sep(w * h, 0.0f);
  for (const auto& t : terms) {
    const auto part = flip_detail::filter_separable(img, w, h, t.g, t.g);
    for (int i = 0; i < w * h; ++i) sep[i] += t.weight * part[i];
  }
  const int r = static_cast<int>(terms[0].g.size() - 1) / 2;
  for (int y = 0; y < h; y += 3)
    for (int x = 0; x < w; x += 3) {
      double s = 0.0;
      for (int j = -r; j <= r; ++j)
        for (int i = -r; i <= r; ++i) {
          double k = 0.0;
          for (const auto& t : terms) k += t.weight * t.g[i + r] * t.g[j + r];
          s += k * img[std::clamp(y + j, 0, h - 1) * w + std::clamp(x + i, 0, w - 1)];
        }
      EXPECT_NEAR(sep[y * w + x], s, 1e-3);
    }
}

TEST(Flip, EdgeDisplacementIsSeenByTheFeatureTerm) {
  // A vertical edge moved by one pixel: the error is concentrated near the edge and zero far from it.
  DisplayImage a = flat(64, 32, 0.2f, 0.2f, 0.2f), b = a;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 64; ++x)
      for (int c = 0; c < 3; ++c) {
        a.rgb[(y * 64 + x) * 3 + c] = x >= 32 ? 0.8f : 0.2f;
        b.rgb[(y * 64 + x) * 3 + c] = x >= 33 ? 0.8f : 0.2f;
      }
  const FlipMap m = ldr_flip(a, b);
  EXPECT_GT(m.error[16 * 64 + 32], 0.3f);
  EXPECT_LT(m.error[16 * 64 + 2], 1e-3f);
  EXPECT_LT(m.error[16 * 64 + 62], 1e-3f);
}

TEST(Flip, RejectsImagesOfDifferentSizes) {
  EXPECT_THROW(ldr_flip(flat(4, 4, 0, 0, 0), flat(4, 5, 0, 0, 0)), std::invalid_argument);
}
