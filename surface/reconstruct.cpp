#include "surface/reconstruct.h"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include "surface/field_zhu_bridson.h"
#include "surface/grid_ops.h"
#include "surface/levelset_particles.h"
#include "surface/marching_cubes.h"
#include "surface/vdb_mesh.h"

namespace mpsfx::surface {

namespace {
// Gaps between two materials thinner than twice this (l0) are closed: each side takes its nearer half. A
// reconstruction's surfaces sit within ~0.1 l0 of the particle cells' faces, so materials whose particles are
// neighbours meet with a gap or overlap of that order; a real film of the surrounding medium between them is
// at least a particle (l0) thick.
constexpr double kInterfaceGap = 0.25;
}  // namespace

double filter_reach(const std::vector<FilterOp>& ops) {
  double reach = 0.0;
  for (const FilterOp& op : ops) {
    switch (op.kind) {
      case FilterOp::Kind::Dilate:
      case FilterOp::Kind::Erode: reach += op.amount; break;
      case FilterOp::Kind::MeanCurvature:
      case FilterOp::Kind::Laplacian: reach += 4.0 * std::sqrt(op.amount); break;  // 4 diffusion lengths
      case FilterOp::Kind::Gaussian: reach += 4.0 * op.amount; break;  // four box passes
      case FilterOp::Kind::Mean:
      case FilterOp::Kind::Median: reach += op.amount; break;
    }
  }
  return reach;
}

Reconstructor::Reconstructor(const SurfaceSettings& settings, double l0, int dimension)
    : s_(settings), l0_(l0), dx_(settings.voxel * l0), dim_(dimension) {
  if (!(l0 > 0)) throw std::invalid_argument("surface: l0 must be positive");
  if (dimension != 2 && dimension != 3) throw std::invalid_argument("surface: dimension must be 2 or 3");
  ensure_openvdb_initialized();
  const double support = s_.method == Method::LevelSet ? s_.levelset.radius + filter_reach(s_.levelset.filters)
                                                       : s_.mc.kernel_radius;
  margin_ = (support + 2.0) * l0_ + 2.0 * dx_;
  calibrate();
}

FloatGrid::Ptr Reconstructor::material_grid(const std::vector<Eigen::Vector3f>& pts) const {
  if (s_.method == Method::LevelSet) {
    FloatGrid::Ptr g = rasterize_particles(pts, s_.levelset.radius * l0_, dx_);
    apply_filters(*g, s_.levelset.filters, l0_, s_.levelset.renormalization);
    if (cal_.levelset_offset != 0.0) dilate_level_set(*g, -cal_.levelset_offset, s_.levelset.renormalization);
    return g;
  }
  return sample_zhu_bridson(pts, cal_.zhu_bridson_radius, s_.mc.kernel_radius * l0_, dx_);
}

void Reconstructor::calibrate() {
  // A lattice block wide enough that its centre column does not see the block's sides: the support of the
  // method plus what the filters reach, on each side.
  const double support_l0 = (margin_ - 2.0 * dx_) / l0_;
  const int half = static_cast<int>(std::ceil(support_l0)) + 1;
  const int nx = 2 * half, ny = half + 2;
  std::vector<Eigen::Vector3f> block;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nx; ++k) block.emplace_back((i + 0.5) * l0_, (j + 0.5) * l0_, (k + 0.5) * l0_);
  const double face = ny * l0_;  // the block's top face: l0/2 above the top layer
  // Sample points spread over one lattice cell at the centre, so the mean height is the cell average.
  constexpr int S = 16;
  auto sample_xz = [&](int a, int b) {
    return Eigen::Vector2d((half + (a + 0.5) / S) * l0_, (half + (b + 0.5) / S) * l0_);
  };

  if (s_.method == Method::MarchingCubes) {
    const double R = s_.mc.kernel_radius * l0_;
    if (!s_.calibrate) {
      cal_.zhu_bridson_radius = 0.5 * l0_;
      return;
    }
    std::vector<Eigen::Vector3d> near;
    for (const auto& p : block) near.push_back(p.cast<double>());
    // phi(x) = |x - xbar(x)| - r = 0 at the face: r is the mean of |x - xbar| over the face.
    double sum = 0.0;
    for (int a = 0; a < S; ++a)
      for (int b = 0; b < S; ++b) {
        const Eigen::Vector2d xz = sample_xz(a, b);
        sum += zhu_bridson_at(near, Eigen::Vector3d(xz.x(), face, xz.y()), 0.0, R);
      }
    cal_.zhu_bridson_radius = sum / (S * S);
    cal_.measured_height = 0.5;
    return;
  }

  if (!s_.calibrate) return;
  // The rasterized spheres' top depends a little on where the lattice sits between voxel centres (voxel sizes
  // that do not divide l0 alias): average over K sub-voxel shifts of the block, vertical ones spanning a voxel.
  constexpr int K = 4;
  double sum = 0.0;
  for (int k = 0; k < K; ++k) {
    const Eigen::Vector3f shift = (float((k + 0.5) / K * dx_) * Eigen::Vector3f(0.7f, 1.0f, 0.3f));
    std::vector<Eigen::Vector3f> shifted(block);
    for (auto& p : shifted) p += shift;
    FloatGrid::Ptr g = rasterize_particles(shifted, s_.levelset.radius * l0_, dx_);
    apply_filters(*g, s_.levelset.filters, l0_, s_.levelset.renormalization);
    for (int a = 0; a < S; ++a)
      for (int b = 0; b < S; ++b) {
        const Eigen::Vector2d xz = sample_xz(a, b) + Eigen::Vector2d(shift.x(), shift.z());
        const double top = face + shift.y();
        const double h = zero_crossing_height(*g, xz.x(), xz.y(), top - 2.0 * l0_, top + 3.0 * l0_ + s_.levelset.radius * l0_);
        if (!std::isfinite(h))
          throw std::invalid_argument("surface: the calibration block has no top surface (do the filters erase it?)");
        sum += h - top;
      }
  }
  const double h = sum / (K * S * S);
  cal_.measured_height = h / l0_ + 0.5;
  cal_.levelset_offset = h;
}

std::vector<Eigen::Vector3f> Reconstructor::particles_3d(const std::vector<Eigen::Vector3f>& pos) const {
  if (dim_ == 3) return pos;
  // Layers j l0 for |z| <= depth/2 + margin: the cross-section of the slab is then that of an infinitely
  // long extrusion, and both methods and their calibration treat the slab exactly like a 3D fluid.
  const int J = static_cast<int>(std::ceil((0.5 * s_.slab_depth + margin_) / l0_));
  std::vector<Eigen::Vector3f> out(pos.size() * (2 * J + 1));
  tbb::parallel_for(std::size_t(0), pos.size(), [&](std::size_t i) {
    for (int j = -J; j <= J; ++j)
      out[i * (2 * J + 1) + (j + J)] = Eigen::Vector3f(pos[i].x(), pos[i].y(), static_cast<float>(j * l0_));
  });
  return out;
}

double Reconstructor::estimate_bytes(std::size_t count, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) const {
  if (count == 0) return 0.0;
  const double reach = margin_;
  Eigen::Vector3d ext = (hi - lo).cwiseMax(0.0) + Eigen::Vector3d::Constant(2.0 * reach);
  double n = static_cast<double>(count);
  if (dim_ == 2) {
    ext.z() = s_.slab_depth + 2.0 * reach;
    n *= 2.0 * std::ceil((0.5 * s_.slab_depth + margin_) / l0_) + 1.0;
  }
  const double box_voxels = ext.x() / dx_ * ext.y() / dx_ * ext.z() / dx_;
  const double ball = 4.0 / 3.0 * M_PI * std::pow(reach / dx_, 3.0);
  const double voxels = std::min(box_voxels, n * ball);
  // mc: float field + int64 vertex index + masks per voxel of the support; levelset: bit masks per voxel
  // of the volume plus float leaves near the surface (bounded here by a quarter of the volume).
  const double per_voxel = s_.method == Method::MarchingCubes ? 14.0 : 2.0;
  return voxels * per_voxel + n * 64.0;  // plus particle copies and partitioning
}

std::vector<MaterialSurface> Reconstructor::reconstruct(const std::vector<MaterialParticles>& mats) const {
  std::vector<FloatGrid::Ptr> grids(mats.size());
  for (std::size_t i = 0; i < mats.size(); ++i) grids[i] = material_grid(particles_3d(mats[i].positions));

  std::vector<MaterialSurface> out(mats.size());
  for (std::size_t i = 0; i < mats.size(); ++i) {
    MaterialSurface& m = out[i];
    m.name = mats[i].name;
    m.particles = mats[i].positions.size();
    std::vector<const FloatGrid*> others;
    for (std::size_t j = 0; j < mats.size(); ++j)
      if (j != i) others.push_back(grids[j].get());
    FloatGrid::Ptr g = grids[i]->deepCopy();
    split_at_interfaces(*g, others, static_cast<float>(kInterfaceGap * l0_));
    if (s_.method == Method::LevelSet) {
      if (dim_ == 2) clip_to_slab(*g, 0.5 * s_.slab_depth);
      m.mesh = level_set_to_mesh(*g, s_.levelset.adaptivity);
      m.level_set = g;
    } else {
      if (dim_ == 2) field_clip_to_slab(*g, 0.5 * s_.slab_depth);
      m.mesh = marching_cubes(*g);
      m.level_set = mesh_to_level_set(m.mesh, dx_);
    }
  }
  return out;
}

}  // namespace mpsfx::surface
