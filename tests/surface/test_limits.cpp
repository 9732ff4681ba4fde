// Limits the grids cannot exceed: memory (estimated before any grid is built) and OpenVDB's 32-bit voxel
// coordinates (non-finite or far positions). Each must be a clear exception, at once, never a crash or a run
// that fills memory.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <limits>

#include "surface/field_zhu_bridson.h"
#include "surface/levelset_particles.h"
#include "surface/reconstruct.h"

using namespace mpsfx::surface;

namespace {
constexpr double l0 = 0.01;

std::vector<Eigen::Vector3f> block(int n) {
  std::vector<Eigen::Vector3f> p;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) p.emplace_back((i + 0.5) * l0, (j + 0.5) * l0, (k + 0.5) * l0);
  return p;
}
}  // namespace

TEST(Limits, AbsurdVoxelIsRefusedBeforeTheCalibration) {
  for (Method m : {Method::LevelSet, Method::MarchingCubes}) {
    SurfaceSettings s;
    s.method = m;
    s.voxel = 0.002;  // 1.25e8 voxels per particle cell
    const auto t0 = std::chrono::steady_clock::now();
    try {
      Reconstructor rec(s, l0, 3, 64e9);
      FAIL() << "no MemoryLimitError";
    } catch (const MemoryLimitError& e) {
      EXPECT_GT(e.needed(), 1e12);  // the calibration block: ~1800 particles x 1.25e8 voxels
      EXPECT_EQ(e.allowed(), 64e9);
      EXPECT_NE(std::string(e.what()).find("calibration"), std::string::npos) << e.what();
    }
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
  }
}

TEST(Limits, FramesBeyondTheLimitAreRefusedBeforeGridWork) {
  SurfaceSettings s;
  // The calibration block (14 x 9 x 14 particles) fits in 4 MB; a 50^3 block (an estimated 13 MB) does not.
  const Reconstructor rec(s, l0, 3, 4e6);
  const auto big = block(50);
  const double need = estimate_surface_bytes(s, l0, 3, big.size());
  EXPECT_GT(need, 4e6);
  try {
    rec.reconstruct({{"water", big}});
    FAIL() << "no MemoryLimitError";
  } catch (const MemoryLimitError& e) {
    EXPECT_NEAR(e.needed(), need, 1e-9 * need);
  }
  EXPECT_NO_THROW(rec.reconstruct({{"water", block(6)}}));
  // Halving the voxel multiplies the grids' part of a large fluid's estimate by 8 (voxels per particle cell);
  // the particles' own part stays.
  SurfaceSettings fine = s;
  fine.voxel = 0.25;
  const double ratio = estimate_surface_bytes(fine, l0, 3, 100000000) / estimate_surface_bytes(s, l0, 3, 100000000);
  EXPECT_GT(ratio, 4.0);
  EXPECT_LT(ratio, 8.0);
}

TEST(Limits, PositionsOutsideTheIndexRangeAreErrors) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<Eigen::Vector3f> with_nan = {{0, 0, 0}, {0.01f, nan, 0}};
  const std::vector<Eigen::Vector3f> far = {{0, 0, 0}, {0, 0, 1e7f}};  // 2e9 voxels of 5 mm
  const double dx = 0.5 * l0;
  for (const auto* pts : {&with_nan, &far}) {
    EXPECT_THROW(rasterize_particles(*pts, l0, dx), std::invalid_argument);
    EXPECT_THROW(sample_zhu_bridson(*pts, 0.5 * l0, 2 * l0, dx), std::invalid_argument);
    const Reconstructor rec(SurfaceSettings{}, l0, 3);
    try {
      rec.reconstruct({{"water", *pts}});
      FAIL() << "no exception";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("particle 1"), std::string::npos) << e.what();
    }
  }
}
