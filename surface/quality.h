#pragma once
// Particle sets with known surfaces and the quality measures taken on them, shared by the tests, the benchmark
// and `mpsfx study surface`, so that the numbers in docs/surface.md all come from the same definitions.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "surface/mesh.h"
#include "surface/reconstruct.h"

namespace mpsfx::surface {

// A ball of particles in concentric shells l0 apart (radii (k + 1/2) l0, k < n), each shell covered evenly by
// Fibonacci points at spacing ~l0: a smooth particle sphere whose surface, like a block's, lies l0/2 beyond
// the outer layer, so the analytic sphere has radius n l0.
std::vector<Eigen::Vector3f> shell_ball(int n, double l0, const Eigen::Vector3f& centre = Eigen::Vector3f::Zero());

// The cell-centred lattice of an nx x ny x nz block of cells l0 wide whose corner is `origin`: particles at
// origin + (i + 1/2, j + 1/2, k + 1/2) l0. Its surface is the box origin .. origin + (nx, ny, nz) l0.
std::vector<Eigen::Vector3f> lattice_block(int nx, int ny, int nz, double l0,
                                           const Eigen::Vector3f& origin = Eigen::Vector3f::Zero());

// A dam-break-like water column of about `target` particles: m x 2m x m cells, m = round(cbrt(target / 2)),
// each particle moved by up to `jitter` (in l0, uniform per axis) as a solver leaves a lattice.
std::vector<Eigen::Vector3f> jittered_column(std::size_t target, double l0, double jitter, std::uint32_t seed = 7);

// The vertices of a block's top face away from its rounded edges: x and z at least `inset` inside the face's
// sides lo..hi (m), y within l0 of the face.
struct TopFace {
  double min = 0.0, max = 0.0, mean = 0.0;  // vertex heights, m
  double min_normal_y = 1.0;                // the least upward vertex normal
  std::size_t vertices = 0;
  double range() const { return max - min; }
};
TopFace top_face(const TriangleMesh& mesh, double face_y, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi,
                 double inset, double l0);
// RMS of those vertices' heights about their mean (m).
double top_face_rms(const TriangleMesh& mesh, double face_y, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi,
                    double inset, double l0);

// The measures of a reconstruction's quality (all lengths in l0, errors relative):
//   ball:      shell_ball(12): |V / V_sphere - 1| and |A / A_sphere - 1|
//   flat top:  a 24 x 10 x 24 block whose lattice is aligned with the voxels (as every simulation's first
//              frame is): top-face range (flatness) and mean height minus the face (offset)
//   alignment: the same block moved by 0, 1/5 ... 4/5 of a voxel along the diagonal: the range of the mean
//              top height over those shifts. A slowly moving flat surface wobbles by this much as its
//              particles cross the voxels (the lattice's bumps, l0 apart, are sampled near Nyquist at 0.5 l0).
//   roughness: the block with every particle moved by up to 0.2 l0 per axis (uniform), as a solver's free
//              surface is disordered: RMS of the top face's vertex heights about their mean. What smoothing buys.
struct Quality {
  double ball_volume_error = 0.0, ball_area_error = 0.0;
  double flatness = 0.0, face_offset = 0.0, alignment_spread = 0.0, roughness = 0.0;
  bool closed = true;  // every mesh measured was a closed manifold
};
Quality measure_quality(const Reconstructor& rec);

}  // namespace mpsfx::surface
