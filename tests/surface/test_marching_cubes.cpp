// Marching Cubes: the generated case table, watertightness on arbitrary sign fields, second-order accuracy
// on an analytic sphere, determinism across thread counts.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <set>

#include <Eigen/Geometry>
#include <tbb/global_control.h>

#include "surface/grid.h"
#include "surface/marching_cubes.h"
#include "surface/mesh_measure.h"

using namespace mpsfx::surface;

namespace {

// Trilinear interpolant of the corner values at a point of the unit cube, and its gradient.
Eigen::Vector3d trilinear_gradient(const std::array<double, 8>& v, const Eigen::Vector3d& p) {
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  for (int c = 0; c < 8; ++c) {
    const int b[3] = {c & 1, (c >> 1) & 1, (c >> 2) & 1};
    double w[3], dw[3];
    for (int k = 0; k < 3; ++k) {
      w[k] = b[k] ? p[k] : 1 - p[k];
      dw[k] = b[k] ? 1 : -1;
    }
    g.x() += v[c] * dw[0] * w[1] * w[2];
    g.y() += v[c] * w[0] * dw[1] * w[2];
    g.z() += v[c] * w[0] * w[1] * dw[2];
  }
  return g;
}

FloatGrid::Ptr grid_from(int n, double dx, const std::function<float(int, int, int)>& f, float background) {
  auto g = FloatGrid::create(background);
  g->setTransform(voxel_transform(dx));
  auto acc = g->getAccessor();
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) acc.setValue(openvdb::Coord(i, j, k), f(i, j, k));
  return g;
}

}  // namespace

TEST(MarchingCubesTable, EveryCaseIsOrientedAndUsesEachCrossingOnce) {
  const MarchingCubesTable& t = marching_cubes_table();
  EXPECT_TRUE(t.triangles[0].empty());
  EXPECT_TRUE(t.triangles[255].empty());
  std::size_t max_tris = 0;
  for (int cfg = 0; cfg < 256; ++cfg) {
    std::array<double, 8> v;
    for (int c = 0; c < 8; ++c) v[c] = ((cfg >> c) & 1) ? -1.0 : 1.0;
    // Crossed edges are exactly the edges the triangles use.
    std::set<int> crossed, used;
    for (int e = 0; e < 12; ++e)
      if ((v[t.edge_corner[e][0]] < 0) != (v[t.edge_corner[e][1]] < 0)) crossed.insert(e);
    for (const auto& tri : t.triangles[cfg])
      for (int k = 0; k < 3; ++k) used.insert(tri[k]);
    EXPECT_EQ(crossed, used) << "case " << cfg;
    max_tris = std::max(max_tris, t.triangles[cfg].size());
    // Vertices at edge midpoints (corner values +-1); each triangle's normal points up the field's gradient.
    auto midpoint = [&](int e) {
      Eigen::Vector3d a(t.edge_corner[e][0] & 1, (t.edge_corner[e][0] >> 1) & 1, (t.edge_corner[e][0] >> 2) & 1);
      Eigen::Vector3d b(t.edge_corner[e][1] & 1, (t.edge_corner[e][1] >> 1) & 1, (t.edge_corner[e][1] >> 2) & 1);
      return Eigen::Vector3d(0.5 * (a + b));
    };
    for (const auto& tri : t.triangles[cfg]) {
      const Eigen::Vector3d a = midpoint(tri[0]), b = midpoint(tri[1]), c = midpoint(tri[2]);
      const Eigen::Vector3d n = (b - a).cross(c - a);
      EXPECT_GT(n.norm(), 1e-9) << "degenerate triangle in case " << cfg;
      EXPECT_GT(n.dot(trilinear_gradient(v, (a + b + c) / 3.0)), 0.0) << "inward triangle in case " << cfg;
    }
  }
  EXPECT_LE(max_tris, 5u);  // as in Lorensen & Cline's 15 classes
}

TEST(MarchingCubes, RandomSignFieldsGiveClosedOrientedManifolds) {
  for (int seed = 1; seed <= 6; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    const int n = 14;
    // Random values inside, positive (outside) on the border so every surface closes.
    auto g = grid_from(n, 0.1, [&](int i, int j, int k) {
      const bool border = i == 0 || j == 0 || k == 0 || i == n - 1 || j == n - 1 || k == n - 1;
      const float x = u(rng);
      return border ? std::abs(x) + 0.01f : x;
    }, 1.0f);
    const TriangleMesh m = marching_cubes(*g);
    ASSERT_GT(m.triangle_count(), 1000u);
    const TopologyReport r = check_topology(m);
    EXPECT_TRUE(r.closed_manifold()) << "seed " << seed << ": boundary " << r.boundary_edges << " non-manifold "
                                     << r.nonmanifold_edges << " misoriented " << r.misoriented_edges;
    EXPECT_EQ(r.euler_characteristic % 2, 0);
    EXPECT_GT(enclosed_volume(m), 0.0);
  }
}

TEST(MarchingCubes, SphereVolumeConvergesAtSecondOrder) {
  const double R = 1.0;
  std::vector<double> err;
  for (double dx : {0.2, 0.1, 0.05}) {
    const int n = static_cast<int>(std::ceil(1.5 * R / dx));
    auto g = FloatGrid::create(float(3 * dx));
    g->setTransform(voxel_transform(dx));
    auto acc = g->getAccessor();
    for (int i = -n; i <= n; ++i)
      for (int j = -n; j <= n; ++j)
        for (int k = -n; k <= n; ++k) {
          const double d = std::sqrt(double(i * i + j * j + k * k)) * dx - R;
          if (std::abs(d) < 3 * dx) acc.setValue(openvdb::Coord(i, j, k), float(d));
          else acc.setValueOff(openvdb::Coord(i, j, k), d < 0 ? float(-3 * dx) : float(3 * dx));
        }
    const TriangleMesh m = marching_cubes(*g);
    EXPECT_TRUE(check_topology(m).closed_manifold());
    err.push_back(std::abs(enclosed_volume(m) / (4.0 / 3.0 * M_PI * R * R * R) - 1.0));
    // Vertices lie on the sphere up to the interpolation error O(dx^2 / R).
    for (const auto& p : m.positions) EXPECT_NEAR(p.cast<double>().norm(), R, 0.6 * dx * dx / R + 1e-6);
  }
  EXPECT_LT(err[0], 0.03);  // 5 voxels per radius
  EXPECT_GT(err[0] / err[1], 3.0);  // halving dx divides the error by about 4
  EXPECT_GT(err[1] / err[2], 3.0);
}

TEST(MarchingCubes, SameMeshForOneAndTwoThreads) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<float> values(40 * 40 * 40);
  for (auto& v : values) v = u(rng);
  auto g = grid_from(40, 0.1, [&](int i, int j, int k) { return values[(i * 40 + j) * 40 + k]; }, 1.0f);
  TriangleMesh a, b;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    a = marching_cubes(*g);
  }
  {
    tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
    b = marching_cubes(*g);
  }
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.triangles, b.triangles);
}
