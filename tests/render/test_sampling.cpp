// Random numbers and warps: the counter-based generator is uniform, decorrelated between pixels and samples, and
// a pure function of its key; warps have the densities the path tracer assumes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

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

TEST(Warps, PolynomialSinCosMatchLibmOverTheTurn) {
  // sincos_turn replaces libm in the warps: within 2 float ulps of 1 of the double-precision values, both ends of
  // each quarter included.
  double worst = 0.0;
  for (int i = 0; i <= 80000; ++i) {
    const float u = static_cast<float>(i) / 80000.0f;
    float c, s;
    sincos_turn(u, c, s);
    const double a = 2.0 * M_PI * static_cast<double>(u);
    worst = std::max({worst, std::abs(c - std::cos(a)), std::abs(s - std::sin(a))});
  }
  EXPECT_LT(worst, 2.5e-7);
}

TEST(Warps, ConcentricDiskIsUniform) {
  // Area preserving: the radius squared is uniform (mean 1/2, each ring of equal area gets its share), the angle
  // too, and no point leaves the disk.
  CounterRng r(3, 3, 3);
  const int n = 200000, rings = 10, sectors = 8;
  std::vector<int> ring(rings, 0), sector(sectors, 0);
  double r2_sum = 0.0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2f d = square_to_disk(r.next(), r.next());
    const double r2 = d.squaredNorm();
    ASSERT_LE(r2, 1.0 + 1e-6);
    r2_sum += r2;
    ++ring[std::min(rings - 1, static_cast<int>(r2 * rings))];
    ++sector[std::min(sectors - 1, static_cast<int>((std::atan2(d.y(), d.x()) + M_PI) / (2 * M_PI) * sectors))];
  }
  EXPECT_NEAR(r2_sum / n, 0.5, 0.003);
  for (int k : ring) EXPECT_NEAR(k, n / rings, 5 * std::sqrt(n / rings));
  for (int k : sector) EXPECT_NEAR(k, n / sectors, 5 * std::sqrt(n / sectors));
}

TEST(Warps, UnitVectorsWithAndWithoutTheNewtonStep) {
  CounterRng r(4, 4, 4);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3f d = square_to_sphere(r.next(), r.next());
    const Eigen::Vector3f near = unit_near(d * (1.0f + 2e-4f * (r.next() - 0.5f)));  // a few hundred ulps off
    EXPECT_NEAR(near.norm(), 1.0f, 3e-7f);
    EXPECT_NEAR(near.dot(d), 1.0f, 3e-7f);
    const Eigen::Vector3f far = unit_near(3.0f * d);  // far from unit length: the exact path
    EXPECT_NEAR(far.norm(), 1.0f, 2e-7f);
  }
  EXPECT_EQ(unit(Eigen::Vector3f::Zero()), Eigen::Vector3f::Zero());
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
