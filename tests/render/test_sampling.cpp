// Random numbers and warps: the counter-based generator is uniform, decorrelated between pixels and samples, and
// a pure function of its key; warps have the densities the path tracer assumes.
#include <gtest/gtest.h>

#include <cmath>

#include "render/sampling.h"

using namespace mpsfx::render;

TEST(CounterRng, UniformByChiSquare) {
  // 64 bins, 640k draws over many (pixel, sample) keys: chi-square with 63 degrees of freedom; the 99.9% point is
  // 103.4.
  std::vector<int> bins(64, 0);
  int n = 0;
  for (std::uint64_t px = 0; px < 2000; ++px)
    for (std::uint32_t s = 0; s < 8; ++s) {
      CounterRng r(0, px, s);
      for (int k = 0; k < 40; ++k) {
        const float u = r.next();
        ASSERT_GE(u, 0.0f);
        ASSERT_LT(u, 1.0f);
        ++bins[static_cast<int>(u * 64)];
        ++n;
      }
    }
  double chi2 = 0.0;
  const double expected = n / 64.0;
  for (int b : bins) chi2 += (b - expected) * (b - expected) / expected;
  EXPECT_LT(chi2, 103.4);
}

TEST(CounterRng, NeighbouringStreamsAreUncorrelated) {
  // Correlation of the k-th number of adjacent pixels, and of adjacent samples: |r| well under 4 / sqrt(n).
  const int n = 50000;
  double sxy = 0, sx = 0, sy = 0, sxx = 0, syy = 0, txy = 0, tx = 0, ty = 0, txx = 0, tyy = 0;
  for (int i = 0; i < n; ++i) {
    CounterRng a(9, i, 0), b(9, i + 1, 0), c(9, i, 1);
    const double x = a.next(), y = b.next(), z = c.next();
    sxy += x * y, sx += x, sy += y, sxx += x * x, syy += y * y;
    txy += x * z, tx += x, ty += z, txx += x * x, tyy += z * z;
  }
  auto corr = [n](double xy, double x, double y, double xx, double yy) {
    return (xy / n - x / n * y / n) / std::sqrt((xx / n - x * x / n / n) * (yy / n - y * y / n / n));
  };
  EXPECT_LT(std::abs(corr(sxy, sx, sy, sxx, syy)), 4.0 / std::sqrt(n));
  EXPECT_LT(std::abs(corr(txy, tx, ty, txx, tyy)), 4.0 / std::sqrt(n));
}

TEST(CounterRng, IsAPureFunctionOfSeedPixelSampleAndCount) {
  CounterRng a(3, 77, 5), b(3, 77, 5), c(4, 77, 5);
  for (int k = 0; k < 10; ++k) {
    const float x = a.next();
    EXPECT_EQ(x, b.next());
    EXPECT_NE(x, c.next());
  }
  EXPECT_EQ(a.count(), 10u);
}

TEST(Warps, CosineHemisphereHasMeanCosineTwoThirds) {
  // E[cos] under p = cos / pi is 2/3; every direction is in the upper hemisphere and of unit length.
  CounterRng r(1, 1, 1);
  double s = 0.0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3f d = square_to_cosine_hemisphere(r.next(), r.next());
    ASSERT_NEAR(d.norm(), 1.0f, 1e-5f);
    ASSERT_GE(d.z(), 0.0f);
    s += d.z();
  }
  EXPECT_NEAR(s / n, 2.0 / 3.0, 0.003);
}

TEST(Warps, UniformSphereIsCentredAndIsotropic) {
  CounterRng r(2, 2, 2);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d d = square_to_sphere(r.next(), r.next()).cast<double>();
    mean += d;
    second += d * d.transpose();
  }
  mean /= n;
  second /= n;
  EXPECT_LT(mean.norm(), 0.01);
  EXPECT_LT((second - Eigen::Matrix3d::Identity() / 3.0).norm(), 0.01);  // E[d d^T] = I / 3
}

TEST(Warps, OrthonormalBasisForAnyNormal) {
  CounterRng r(5, 5, 5);
  for (int i = 0; i < 1000; ++i) {
    Eigen::Vector3f n = square_to_sphere(r.next(), r.next());
    if (i == 0) n = {0, 0, -1};  // the branch's singular case
    Eigen::Vector3f t, b;
    orthonormal_basis(n, t, b);
    EXPECT_NEAR(t.norm(), 1.0f, 1e-5f);
    EXPECT_NEAR(b.norm(), 1.0f, 1e-5f);
    EXPECT_NEAR(t.dot(n), 0.0f, 1e-5f);
    EXPECT_NEAR(b.dot(n), 0.0f, 1e-5f);
    EXPECT_NEAR(t.cross(b).dot(n), 1.0f, 1e-5f);  // right-handed
  }
}

TEST(Mis, PowerHeuristicWeightsSumToOne) {
  for (float a : {0.1f, 1.0f, 7.0f})
    for (float b : {0.0f, 0.5f, 3.0f}) EXPECT_NEAR(power_heuristic(a, b) + power_heuristic(b, a), 1.0f, 1e-6f);
}
