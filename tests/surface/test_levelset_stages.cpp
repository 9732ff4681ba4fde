// The level-set method's grid stages against exact answers: one sphere's distance field, culling that changes
// nothing, mean-curvature flow's shrinking law, offsets, CSG difference, the slab clip.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <openvdb/tools/Interpolation.h>

#include "surface/grid_ops.h"
#include "surface/levelset_particles.h"
#include "surface/mesh_measure.h"
#include "surface/vdb_mesh.h"

using namespace mpsfx::surface;

namespace {

std::vector<Eigen::Vector3f> lattice_block(int nx, int ny, int nz, double l0) {
  std::vector<Eigen::Vector3f> p;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k) p.emplace_back((i + 0.5) * l0, (j + 0.5) * l0, (k + 0.5) * l0);
  return p;
}

double sphere_volume(double r) { return 4.0 / 3.0 * M_PI * r * r * r; }

}  // namespace

TEST(LevelSetStages, OneParticleIsASphere) {
  const double dx = 0.1, r = 1.0;  // 10 voxels
  const Eigen::Vector3f c(0.013f, -0.027f, 0.041f);
  auto g = rasterize_particles({c}, r, dx);
  EXPECT_FLOAT_EQ(g->background(), float(kHalfWidth * dx));
  // Band values: distances to the sphere to first order in dx. The rasterizer's own values are exact here;
  // the fast-sweeping pass that fixes the interiors of particle blocks (first-order upwind) costs up to 0.41 dx
  // at a few voxels and 0.06 dx on average (measured: OpenVDB's sdfToSdf on createLevelSetSphere does the same).
  double worst = 0.0;
  for (auto it = g->cbeginValueOn(); it; ++it) {
    const openvdb::Vec3d x = g->indexToWorld(it.getCoord());
    const double exact = (Eigen::Vector3d(x.x(), x.y(), x.z()) - c.cast<double>()).norm() - r;
    if (std::abs(exact) < 2 * dx) worst = std::max(worst, std::abs(*it - exact));
  }
  EXPECT_LT(worst, 0.45 * dx);
  const TriangleMesh m = level_set_to_mesh(*g, 0.0);
  EXPECT_TRUE(check_topology(m).closed_manifold());
  // volumeToMesh places its vertices inside the cells (a dual mesher): a slightly smaller sphere.
  EXPECT_NEAR(enclosed_volume(m) / sphere_volume(r), 1.0, 0.03);
  for (const auto& p : m.positions) EXPECT_NEAR((p - c).norm(), r, 0.15 * dx);
}

TEST(LevelSetStages, RejectsSpheresBelowOneAndAHalfVoxels) {
  EXPECT_THROW(rasterize_particles({Eigen::Vector3f::Zero()}, 0.14, 0.1), std::invalid_argument);
  EXPECT_NO_THROW(rasterize_particles({Eigen::Vector3f::Zero()}, 0.15, 0.1));
}

TEST(LevelSetStages, CullingBuriedParticlesChangesNothing) {
  const double l0 = 0.01;
  // A lattice block and an irregular blob (jittered lattice, some particles missing).
  std::vector<Eigen::Vector3f> blob;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> jitter(-0.2f * float(l0), 0.2f * float(l0));
  std::uniform_real_distribution<float> keep(0, 1);
  for (const auto& p : lattice_block(18, 14, 16, l0))
    if (keep(rng) > 0.03f) blob.push_back(p + Eigen::Vector3f(jitter(rng), jitter(rng), jitter(rng)));
  for (const auto& pts : {lattice_block(20, 20, 20, l0), blob}) {
    for (double dx : {0.5 * l0, 0.37 * l0}) {
      RasterStats culled, all;
      auto a = rasterize_particles(pts, l0, dx, &culled, true);
      auto b = rasterize_particles(pts, l0, dx, &all, false);
      EXPECT_LT(culled.rasterized, pts.size() * 3 / 4) << "culling should skip the buried core";
      EXPECT_EQ(all.rasterized, pts.size());
      // Same zero crossing: identical meshes.
      const TriangleMesh ma = level_set_to_mesh(*a, 0.0), mb = level_set_to_mesh(*b, 0.0);
      EXPECT_EQ(ma.triangle_count(), mb.triangle_count());
      EXPECT_LT(hausdorff_distance(ma, mb), 1e-6 * l0);
      EXPECT_TRUE(check_topology(ma).closed_manifold());
    }
  }
}

namespace {
double mesh_radius(const FloatGrid& g) { return std::cbrt(enclosed_volume(level_set_to_mesh(g, 0.0)) * 3.0 / (4.0 * M_PI)); }
}  // namespace

TEST(LevelSetStages, MeanCurvatureFlowFollowsTheSphereLaw) {
  // phi_t = H |grad phi|, H the mean of the principal curvatures: R(t)^2 = R0^2 - 2 t. Time in l0^2.
  const double l0 = 0.01, dx = l0 / 3.0;
  const double t = 2.0;
  for (auto renorm : {Renormalization::Weno5, Renormalization::FirstOrder}) {
    auto g = rasterize_particles({Eigen::Vector3f::Zero()}, 4 * l0, dx);
    const double R0 = mesh_radius(*g);
    apply_filters(*g, {{FilterOp::Kind::MeanCurvature, t}}, l0, renorm);
    const double R = mesh_radius(*g), expected = std::sqrt(R0 * R0 - 2.0 * t * l0 * l0);
    // WENO5 re-normalisation: the law to 2% of the distance moved; first order: about 12% too fast.
    const double tol = (renorm == Renormalization::Weno5 ? 0.02 : 0.16) * (R0 - expected);
    EXPECT_NEAR(R, expected, tol) << (renorm == Renormalization::Weno5 ? "weno5" : "first order");
    EXPECT_GT(R0 - R, 0.4 * l0);
  }
}

TEST(LevelSetStages, OffsetsMoveTheSurfaceByTheirDistance) {
  const double l0 = 0.01, dx = 0.25 * l0;
  for (auto renorm : {Renormalization::Weno5, Renormalization::FirstOrder})
    for (double d : {0.7, -1.3}) {  // l0; more than one voxel, so it is applied in steps
      auto g = rasterize_particles({Eigen::Vector3f::Zero()}, 4 * l0, dx);
      const double R0 = mesh_radius(*g);
      apply_filters(*g, {{d > 0 ? FilterOp::Kind::Dilate : FilterOp::Kind::Erode, std::abs(d)}}, l0, renorm);
      // Offsets come out short by the re-normalisation's error on the fast-swept band: <= 2% with WENO5,
      // <= 6% first order (measured 1.7% and 4-5.4%).
      const double tol = (renorm == Renormalization::Weno5 ? 0.02 : 0.06) * std::abs(d) * l0;
      EXPECT_NEAR(mesh_radius(*g) - R0, d * l0, tol) << d;
    }
}

TEST(LevelSetStages, InterfaceSplitGivesOneSharedSurface) {
  // Two overlapping spheres (radius 1, centres 1.9 apart, overlapping by less than the band as neighbouring
  // materials do): each keeps the part nearer to it; the shared wall is the bisecting plane x = 0.95, meshed
  // identically from both sides.
  const double dx = 0.05;
  auto a = rasterize_particles({Eigen::Vector3f::Zero()}, 1.0, dx);
  auto b = rasterize_particles({Eigen::Vector3f(1.9f, 0, 0)}, 1.0, dx);
  auto pa = a->deepCopy(), pb = b->deepCopy();
  split_at_interfaces(*pa, {b.get()}, 0.0f);
  split_at_interfaces(*pb, {a.get()}, 0.0f);
  const TriangleMesh ma = level_set_to_mesh(*pa, 0.0), mb = level_set_to_mesh(*pb, 0.0);
  EXPECT_TRUE(check_topology(ma).closed_manifold());
  EXPECT_TRUE(check_topology(mb).closed_manifold());
  // Each is a sphere cut at x = 0.95: cap height 1.95 from the far pole.
  const double h = 1.95, cap = M_PI * h * h * (3 * 1.0 - h) / 3.0;
  EXPECT_NEAR(enclosed_volume(ma) / cap, 1.0, 0.02);
  EXPECT_NEAR(enclosed_volume(mb) / cap, 1.0, 0.02);
  EXPECT_NEAR(bounding_box(ma).max.x(), 0.95, 0.1 * dx);
  EXPECT_NEAR(bounding_box(mb).min.x(), 0.95, 0.1 * dx);
  // The wall, away from its rim (where it meets the spheres), is one surface: a's wall vertices lie on b's mesh.
  double worst = 0.0;
  std::size_t checked = 0;
  for (const auto& p : ma.positions) {
    if (!(p.x() > 0.95 - 0.5 * dx && std::hypot(p.y(), p.z()) < 0.2)) continue;
    double best = 1e9;
    for (const auto& t : mb.triangles)
      best = std::min(best, point_triangle_distance(p.cast<double>(), mb.positions[t[0]].cast<double>(),
                                                    mb.positions[t[1]].cast<double>(), mb.positions[t[2]].cast<double>()));
    worst = std::max(worst, best);
    ++checked;
  }
  EXPECT_GT(checked, 20u);
  EXPECT_LT(worst, 1e-3 * dx);
  // A thin gap (0.1 between spheres 2.1 apart) is closed at the bisector where both are within `gap` (0.12);
  // a thick one (0.4) is left alone.
  for (double sep : {2.1, 2.4}) {
    auto far = rasterize_particles({Eigen::Vector3f(float(sep), 0, 0)}, 1.0, dx);
    auto pa2 = a->deepCopy();
    split_at_interfaces(*pa2, {far.get()}, 0.12f);
    const double expect = sep < 2.2 ? 0.5 * sep : 1.0;
    EXPECT_NEAR(bounding_box(level_set_to_mesh(*pa2, 0.0)).max.x(), expect, 0.1 * dx) << sep;
  }
  // A sphere far from the other is untouched.
  auto c = rasterize_particles({Eigen::Vector3f(5, 0, 0)}, 1.0, dx);
  auto pc = a->deepCopy();
  split_at_interfaces(*pc, {c.get()}, 0.1f);
  EXPECT_EQ(level_set_to_mesh(*pc, 0.0).positions, level_set_to_mesh(*a, 0.0).positions);
}

TEST(LevelSetStages, SlabClipKeepsTheMiddleOfASphere) {
  const double dx = 0.05, R = 1.0, h = 0.4;
  auto g = rasterize_particles({Eigen::Vector3f::Zero()}, R, dx);
  clip_to_slab(*g, h);
  const TriangleMesh m = level_set_to_mesh(*g, 0.0);
  EXPECT_TRUE(check_topology(m).closed_manifold());
  const double exact = M_PI * (2 * h * R * R - 2.0 / 3.0 * h * h * h);  // sphere between z = -h and z = h
  EXPECT_NEAR(enclosed_volume(m) / exact, 1.0, 0.015);
  const Box3 b = bounding_box(m);
  EXPECT_NEAR(b.min.z(), -h, 0.2 * dx);
  EXPECT_NEAR(b.max.z(), h, 0.2 * dx);
}

TEST(LevelSetStages, ZeroCrossingHeightOfAPlane) {
  // A block's top found by the vertical search, to a small fraction of a voxel.
  const double l0 = 0.01, dx = 0.25 * l0;
  auto g = rasterize_particles(lattice_block(12, 6, 12, l0), 2.0 * l0, dx);
  const double h = zero_crossing_height(*g, 6.5 * l0, 6.5 * l0, 4 * l0, 10 * l0);
  // Top particle layer at 5.5 l0, sphere radius 2 l0: the union's top is at 7.5 l0 above a particle.
  EXPECT_NEAR(h, 7.5 * l0, 0.05 * dx);
  EXPECT_TRUE(std::isnan(zero_crossing_height(*g, 6.5 * l0, 6.5 * l0, 20 * l0, 30 * l0)));
}
