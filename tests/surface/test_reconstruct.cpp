// Surface quality of both methods against analytic shapes: a ball (volume and area converge as the voxel
// shrinks), a flat-topped block (no bumps), closed outward-facing meshes, temporal coherence, an air bubble
// in water (a cavity at the interface), the 2D slab.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "surface/levelset_particles.h"
#include "surface/mesh_measure.h"
#include "surface/quality.h"
#include "surface/reconstruct.h"

using namespace mpsfx::surface;

namespace {

constexpr double l0 = 0.01;

SurfaceSettings settings(Method m, double voxel = SurfaceSettings{}.voxel) {
  SurfaceSettings s;
  s.method = m;
  s.voxel = voxel;
  return s;
}
const char* name(Method m) { return m == Method::LevelSet ? "levelset" : "mc"; }

std::vector<Eigen::Vector3f> shell_ball(int n, const Eigen::Vector3f& centre = Eigen::Vector3f::Zero()) {
  return mpsfx::surface::shell_ball(n, l0, centre);
}
std::vector<Eigen::Vector3f> block(int nx, int ny, int nz) { return lattice_block(nx, ny, nz, l0); }

TriangleMesh surface_of(const Reconstructor& r, const std::vector<Eigen::Vector3f>& p) {
  return r.reconstruct({{"water", p}})[0].mesh;
}

}  // namespace

TEST(Reconstruct, BallVolumeAndAreaConvergeToTheSphere) {
  const int n = 12;
  const double R = n * l0;
  const auto ball = shell_ball(n);
  for (Method m : {Method::LevelSet, Method::MarchingCubes}) {
    // The method's own converged surface: the same settings at a voxel of 0.2 l0.
    const TriangleMesh converged = surface_of(Reconstructor(settings(m, 0.2), l0, 3), ball);
    std::vector<double> ev, ea, hd;
    for (double voxel : {0.6, 0.45, 1.0 / 3.0}) {
      const Reconstructor rec(settings(m, voxel), l0, 3);
      const TriangleMesh mesh = surface_of(rec, ball);
      // The levelset method smooths by mean-curvature flow for a time fixed in l0^2, so it converges to the
      // sphere after that flow, R_t^2 = R^2 - 2t (the law tested in LevelSetStages), not to the sphere: 3t/R^2
      // = 0.5% of volume for t = l0^2/4 at R = 12 l0, whatever the voxel.
      double t = 0.0;
      if (m == Method::LevelSet)
        for (const FilterOp& op : rec.settings().levelset.filters) t += flow_time(op, l0, rec.voxel_size());
      const double Rt = std::sqrt(R * R - 2.0 * t);
      const double V = enclosed_volume(mesh), A = surface_area(mesh);
      ev.push_back(std::abs(V / (4.0 / 3.0 * M_PI * Rt * Rt * Rt) - 1.0));
      ea.push_back(std::abs(A / (4.0 * M_PI * Rt * Rt) - 1.0));
      hd.push_back(hausdorff_distance(mesh, converged));
      // Stated, at voxels 0.6 / 0.45 / 0.33 l0 (measured): against the flowed sphere, volume 0.8% (levelset
      // 0.28/0.49/0.29 %, mc 0.70/0.56/0.50 %) and area 0.5% (levelset 0.15/0.31/0.19 %, mc 0.43/0.35/0.31 %);
      // against the sphere itself, volume 1.5% (levelset 0.78/1.05/0.83 %).
      EXPECT_LT(ev.back(), 0.008) << name(m) << " voxel " << voxel;
      EXPECT_LT(ea.back(), 0.005) << name(m) << " voxel " << voxel;
      EXPECT_LT(std::abs(V / (4.0 / 3.0 * M_PI * R * R * R) - 1.0), 0.015) << name(m) << " voxel " << voxel;
      // Outward normals: every vertex normal points away from the centre.
      std::size_t inward = 0;
      for (std::size_t i = 0; i < mesh.positions.size(); ++i) inward += mesh.normals[i].dot(mesh.positions[i]) <= 0;
      EXPECT_EQ(inward, 0u) << name(m);
      EXPECT_TRUE(check_topology(mesh).closed_manifold()) << name(m) << " voxel " << voxel;
      EXPECT_EQ(check_topology(mesh).euler_characteristic, 2) << name(m);
    }
    // The trend: each refinement brings the mesh closer to the converged surface (measured: levelset 0.052 /
    // 0.030 / 0.013 l0, mc 0.043 / 0.026 / 0.018 l0). For mc, whose field has no flow, volume and area also
    // come closer to the sphere at each step; the levelset method's volume error against the flowed sphere
    // stays at 0.25-0.45% from 0.66 l0 down (the spheres' l0-scale bumps on a curved shell, not the voxels).
    EXPECT_LT(hd[1], hd[0]) << name(m);
    EXPECT_LT(hd[2], hd[1]) << name(m);
    if (m == Method::MarchingCubes) {
      EXPECT_LT(ev[1], ev[0]);
      EXPECT_LT(ev[2], ev[1]);
      EXPECT_LT(ea[1], ea[0]);
      EXPECT_LT(ea[2], ea[1]);
    }
  }
}

TEST(Reconstruct, FlatToppedBlockHasAFlatTopOnItsFace) {
  const int nx = 24, ny = 10;
  const double face = ny * l0;
  const auto pts = block(nx, ny, nx);
  for (Method m : {Method::LevelSet, Method::MarchingCubes}) {
    const Reconstructor rec(settings(m), l0, 3);
    const TriangleMesh mesh = surface_of(rec, pts);
    EXPECT_TRUE(check_topology(mesh).closed_manifold());
    // The top, away from the rounded edges (4 l0 in from each side).
    double lo = 1e9, hi = -1e9, sum = 0;
    std::size_t count = 0;
    for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
      const Eigen::Vector3f& p = mesh.positions[i];
      if (p.y() < face - l0 || p.x() < 4 * l0 || p.x() > (nx - 4) * l0 || p.z() < 4 * l0 || p.z() > (nx - 4) * l0) continue;
      lo = std::min(lo, double(p.y()));
      hi = std::max(hi, double(p.y()));
      sum += p.y();
      ++count;
      EXPECT_GT(mesh.normals[i].y(), 0.99f) << name(m);
    }
    ASSERT_GT(count, 500u);
    // Stated: flat to 0.05 l0 (levelset; measured 0.043) and 0.02 l0 (mc; 0.010), on the face to 0.03 l0
    // (measured -0.007 and -0.017 l0).
    EXPECT_LT(hi - lo, (m == Method::LevelSet ? 0.05 : 0.02) * l0) << name(m);
    EXPECT_NEAR(sum / count, face, 0.03 * l0) << name(m);
  }
}

TEST(Reconstruct, SlowlyMovingBallStaysCoherentBetweenFrames) {
  // Two frames 1/30 s apart of a ball moving at 0.3 l0 per frame... far less than a voxel.
  const Eigen::Vector3f shift(0.03f * float(l0), 0.02f * float(l0), -0.01f * float(l0));
  const auto a = shell_ball(8), b = shell_ball(8, shift);
  for (Method m : {Method::LevelSet, Method::MarchingCubes}) {
    const Reconstructor rec(settings(m), l0, 3);
    const TriangleMesh ma = surface_of(rec, a), mb = surface_of(rec, b);
    // Stated: the meshes are no farther apart than the motion plus 0.1 l0 (no popping as the particles cross
    // voxel boundaries); and moving frame 0's mesh by the motion leaves less than 0.1 l0 (measured: 0.075 and
    // 0.052 l0 levelset, 0.043 and 0.009 l0 mc, for a motion of 0.037 l0).
    EXPECT_LT(hausdorff_distance(ma, mb), shift.norm() + 0.1 * l0) << name(m);
    TriangleMesh moved = ma;
    Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
    t.topRightCorner<3, 1>() = shift.cast<double>();
    moved.transform(t);
    EXPECT_LT(hausdorff_distance(moved, mb), 0.1 * l0) << name(m);
  }
}

TEST(Reconstruct, AirBubbleLeavesACavityInTheWater) {
  const int n = 20;
  const Eigen::Vector3f c(10 * l0, 10 * l0, 10 * l0);
  const double rb = 5 * l0;
  MaterialParticles water{"water", {}}, air{"air", {}};
  for (const auto& p : block(n, n, n)) ((p - c).norm() < rb ? air : water).positions.push_back(p);
  for (Method m : {Method::LevelSet, Method::MarchingCubes}) {
    const Reconstructor rec(settings(m), l0, 3);
    const auto out = rec.reconstruct({water, air});
    ASSERT_EQ(out.size(), 2u);
    const TriangleMesh& w = out[0].mesh;
    const TriangleMesh& a = out[1].mesh;
    const TopologyReport tw = check_topology(w);
    EXPECT_TRUE(tw.closed_manifold()) << name(m);
    EXPECT_EQ(tw.euler_characteristic, 4) << name(m) << ": outer shell plus the cavity";
    EXPECT_TRUE(check_topology(a).closed_manifold()) << name(m);
    // Volumes against the particles' own (one cell each). The bubble comes out small (measured: levelset 7.0%,
    // mc 3.2%; the water 0.9% and 0.3%): both kernels pull a convex surface in and a concave one out, so the
    // interface sits inside the bubble; for levelset the mean-curvature flow adds its own shrinking, t/R on
    // each side of the interface (3t/R^2 = 3% of volume for t = l0^2/4 at R = 5 l0).
    // Stated: 10% (levelset) and 5% (mc) for the bubble, 3% for the water. The cavity matches the bubble to
    // 1e-3 of its volume and 0.05 voxel (measured: 2e-4 and 0.041 voxel levelset, 5e-4 and 0.023 mc).
    const double cell = l0 * l0 * l0;
    EXPECT_NEAR(enclosed_volume(a) / (air.positions.size() * cell), 1.0, m == Method::LevelSet ? 0.10 : 0.05) << name(m);
    EXPECT_NEAR(enclosed_volume(w) / (water.positions.size() * cell), 1.0, 0.03) << name(m);
    // The cavity's wall is the bubble's surface, met from the other side: the water's inner shell and the
    // bubble's mesh coincide (same zero crossings of psi_water = -psi_air).
    TriangleMesh cavity = w;
    cavity.triangles.clear();
    for (const auto& t : w.triangles)
      if ((w.positions[t[0]] - c).norm() < rb + 2 * l0) cavity.triangles.push_back(t);
    cavity.remove_unreferenced_and_degenerate();
    ASSERT_GT(cavity.triangle_count(), 100u);
    EXPECT_NEAR(enclosed_volume(cavity), -enclosed_volume(a), 1e-3 * enclosed_volume(a)) << name(m);
    EXPECT_LT(hausdorff_distance(cavity, a), 0.05 * rec.voxel_size()) << name(m);
  }
}

TEST(Reconstruct, TwoDimensionalCacheBecomesAClosedSlab) {
  // A 2D rectangle 20 l0 x 8 l0 of particles, surfaced as a slab 6 l0 deep.
  std::vector<Eigen::Vector3f> p;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 8; ++j) p.emplace_back((i + 0.5) * l0, (j + 0.5) * l0, 0.0f);
  for (Method m : {Method::LevelSet, Method::MarchingCubes}) {
    SurfaceSettings s = settings(m);
    s.slab_depth = 6 * l0;
    const Reconstructor rec(s, l0, 2);
    const TriangleMesh mesh = rec.reconstruct({{"water", p}})[0].mesh;
    EXPECT_TRUE(check_topology(mesh).closed_manifold()) << name(m);
    const Box3 b = bounding_box(mesh);
    // Depth: the slab faces, to a quarter voxel (the meshers bevel the edges by less).
    EXPECT_NEAR(b.min.z(), -3 * l0, 0.25 * rec.voxel_size()) << name(m);
    EXPECT_NEAR(b.max.z(), 3 * l0, 0.25 * rec.voxel_size()) << name(m);
    // Cross-section: the rectangle's faces (l0/2 beyond the outer particles).
    EXPECT_NEAR(b.min.x(), 0.0, 0.1 * l0) << name(m);
    EXPECT_NEAR(b.max.x(), 20 * l0, 0.1 * l0) << name(m);
    EXPECT_NEAR(b.min.y(), 0.0, 0.1 * l0) << name(m);
    EXPECT_NEAR(b.max.y(), 8 * l0, 0.1 * l0) << name(m);
    // Volume: cross-section area times depth, less the rounded edges (measured 1.7% and 1.4% short; to 4%).
    EXPECT_NEAR(enclosed_volume(mesh) / (20 * 8 * 6 * l0 * l0 * l0), 1.0, 0.04) << name(m);
    // The mid-plane section is the 2D rectangle: vertices near z = 0 lie on its outline.
    for (const auto& q : mesh.positions) {
      if (std::abs(q.z()) > 0.5 * l0) continue;
      const double dx = std::min(std::abs(double(q.x())), std::abs(q.x() - 20 * l0));
      const double dy = std::min(std::abs(double(q.y())), std::abs(q.y() - 8 * l0));
      EXPECT_LT(std::min(dx, dy), 0.6 * l0) << name(m);  // within the edge rounding of a side
    }
  }
}

TEST(Reconstruct, FlatTopHardlyMovesAsTheLatticeCrossesTheVoxels) {
  // A 24 x 10 x 24 lattice block moved by 0, 1/5 ... 4/5 of a voxel (surface/quality.h). At a voxel that
  // divides l0 the lattice's bumps alias coherently over the whole face and its mean height follows the
  // shift (measured at 0.5 l0: levelset 0.081, mc 0.010 l0); the default voxel (0.6 l0) spreads the phases.
  // Stated: below 0.02 l0 at the defaults (measured: levelset 0.016, mc 0.016), with the disordered block's top
  // rough by less than 0.1 l0 RMS (measured 0.053 and 0.082) and every mesh closed.
  for (Method m : {Method::LevelSet, Method::MarchingCubes}) {
    const Reconstructor rec(settings(m), l0, 3);
    const Quality q = measure_quality(rec);
    EXPECT_LT(q.alignment_spread, 0.02) << name(m);
    EXPECT_LT(q.roughness, 0.1) << name(m);
    EXPECT_TRUE(q.closed) << name(m);
  }
}

