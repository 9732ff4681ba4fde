// OpenVDB tool instantiations for the level-set stages (see levelset_particles.h). Kept in one translation unit:
// it is the slowest file of the layer to compile.
#include "surface/levelset_particles.h"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <openvdb/tools/ChangeBackground.h>
#include <openvdb/tools/Composite.h>
#include <openvdb/tools/FastSweeping.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/LevelSetFilter.h>
#include <openvdb/tools/LevelSetTracker.h>
#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/ParticlesToLevelSet.h>
#include <openvdb/tools/Prune.h>
#include <tbb/blocked_range.h>
#include <tbb/combinable.h>
#include <openvdb/tree/LeafManager.h>
#include <tbb/parallel_for.h>

#include "surface/grid_ops.h"
#include "surface/sphere_mask.h"

namespace mpsfx::surface {

namespace {

using openvdb::Coord;
using openvdb::MaskTree;

// Band half-width the spheres are rasterized with, voxels (see rasterize_particles).
constexpr int kRasterHalfWidth = 1;

// The particle list ParticlesToLevelSet and PointPartitioner expect (OpenVDB's duck-typed interface).
struct SphereList {
  using PosType = openvdb::Vec3R;
  const std::vector<openvdb::Vec3R>* p = nullptr;
  double radius = 0.0;
  std::size_t size() const { return p->size(); }
  void getPos(std::size_t i, openvdb::Vec3R& x) const { x = (*p)[i]; }
  void getPosRad(std::size_t i, openvdb::Vec3R& x, openvdb::Real& r) const { x = (*p)[i]; r = radius; }
};

// Re-normalisation after each tracker step (see Renormalization in settings.h).
template <typename Tracker>
void set_renormalization(Tracker& t, Renormalization r) {
  if (r == Renormalization::Weno5) {
    t.setSpatialScheme(openvdb::math::HJWENO5_BIAS);
    t.setTemporalScheme(openvdb::math::TVD_RK1);
    t.setNormCount(3);
  } else {
    t.setSpatialScheme(openvdb::math::FIRST_BIAS);
    t.setTemporalScheme(openvdb::math::TVD_RK1);
    t.setNormCount(1);
  }
}

Coord nearest_voxel(const Eigen::Vector3f& p, double inv_dx) {
  return Coord(int(std::lround(p.x() * inv_dx)), int(std::lround(p.y() * inv_dx)), int(std::lround(p.z() * inv_dx)));
}

// Active voxels within `width` voxels (Chebyshev) of a sign change between face neighbours.
MaskTree::Ptr band_around_sign_changes(const FloatGrid::TreeType& tree, int width) {
  openvdb::tree::LeafManager<const FloatGrid::TreeType> leaves(tree);
  tbb::combinable<MaskTree> local([] { return MaskTree(false); });
  leaves.foreach([&](const FloatGrid::TreeType::LeafNodeType& leaf, std::size_t) {
    openvdb::tree::ValueAccessor<const FloatGrid::TreeType> acc(tree);
    openvdb::tree::ValueAccessor<MaskTree> out(local.local());
    static const Coord nb[6] = {Coord(1, 0, 0), Coord(-1, 0, 0), Coord(0, 1, 0),
                                Coord(0, -1, 0), Coord(0, 0, 1), Coord(0, 0, -1)};
    for (auto it = leaf.cbeginValueOn(); it; ++it) {
      const Coord c = it.getCoord();
      const bool inside = *it < 0;
      for (const Coord& d : nb)
        if ((acc.getValue(c + d) < 0) != inside) {
          out.setValueOn(c);
          break;
        }
    }
  });
  auto band = std::make_shared<MaskTree>(false);
  local.combine_each([&](MaskTree& t) { band->topologyUnion(t); });
  openvdb::tools::dilateActiveValues(*band, width, openvdb::tools::NN_FACE_EDGE_VERTEX, openvdb::tools::IGNORE_TILES);
  return band;
}

}  // namespace

FloatGrid::Ptr rasterize_particles(const std::vector<Eigen::Vector3f>& pts, double radius, double dx, RasterStats* stats,
                                   bool cull_buried) {
  ensure_openvdb_initialized();
  const double R = radius / dx;  // voxel units
  if (!(R >= kMinRadiusVoxels - 1e-9))
    throw std::invalid_argument(fmt::format("particle radius {:.3g} m is {:.2f} voxels; the level-set rasterizer needs "
                                            ">= {:g} voxels (smaller voxel or larger radius)", radius, R,
                                            kMinRadiusVoxels));
  auto grid = FloatGrid::create(static_cast<float>(kRasterHalfWidth * dx));
  grid->setTransform(voxel_transform(dx));
  grid->setGridClass(openvdb::GRID_LEVEL_SET);
  RasterStats st;
  st.particles = pts.size();
  if (pts.empty()) {
    openvdb::tools::changeLevelSetBackground(grid->tree(), float(kHalfWidth * dx));
    if (stats) *stats = st;
    return grid;
  }
  check_index_range(pts, dx, radius + 8.0 * dx);  // the sphere, its band and the erosions below
  const double inv_dx = 1.0 / dx;

  // Buried voxels: inside, and so are all 26 neighbours, so no edge from them crosses the surface. Their value
  // only has to say "inside": they are filled as inactive inside values, which ParticlesToLevelSet skips.
  MaskTree::Ptr buried = cull_buried ? inside_sphere_mask(pts, R, inv_dx) : std::make_shared<MaskTree>(false);
  openvdb::tools::erodeActiveValues(*buried, 1, openvdb::tools::NN_FACE_EDGE_VERTEX, openvdb::tools::IGNORE_TILES);
  // A particle writes only voxels closer than R + w to it, which lie within Chebyshev distance K of its nearest
  // voxel. If all of those are buried, its sphere changes no voxel that is not buried: it is not rasterized.
  // Every other voxel then gets exactly the value full rasterization gives (its minimising sphere is kept).
  MaskTree culled(*buried);
  const int K = static_cast<int>(std::ceil(R + kRasterHalfWidth + 0.5));
  openvdb::tools::erodeActiveValues(culled, K, openvdb::tools::NN_FACE_EDGE_VERTEX, openvdb::tools::IGNORE_TILES);
  {
    // Buried voxels: inactive inside values. The other voxels of their leaves: active outside values, for two
    // reasons: the spheres overwrite them with min(), and a leaf with an active voxel is never collapsed by the
    // pruneLevelSet that ParticlesToLevelSet runs after each thread's CSG union (it would give a leaf of
    // inactive voxels of both signs a single sign). Leaves wholly buried become inside tiles.
    FloatGrid::TreeType filled(*buried, grid->background(), -grid->background(), openvdb::TopologyCopy());
    const float bg = grid->background();
    openvdb::tree::LeafManager<FloatGrid::TreeType> filled_leaves(filled);
    filled_leaves.foreach([&](FloatGrid::TreeType::LeafNodeType& leaf, std::size_t) {
      for (openvdb::Index i = 0; i < FloatGrid::TreeType::LeafNodeType::SIZE; ++i) {
        if (leaf.isValueOn(i)) leaf.setValueOff(i, -bg);
        else leaf.setValueOn(i, bg);
      }
    });
    openvdb::tools::prune(filled);
    grid->setTree(std::make_shared<FloatGrid::TreeType>(std::move(filled)));
  }
  std::vector<openvdb::Vec3R> kept;
  {
    // In the particles' order (chunks filtered in parallel, then joined in order).
    constexpr std::size_t kChunk = 16384;
    std::vector<std::vector<openvdb::Vec3R>> chunks((pts.size() + kChunk - 1) / kChunk);
    tbb::parallel_for(std::size_t(0), chunks.size(), [&](std::size_t c) {
      openvdb::tree::ValueAccessor<const MaskTree> acc(culled);
      for (std::size_t i = c * kChunk, e = std::min(pts.size(), i + kChunk); i < e; ++i)
        if (!acc.isValueOn(nearest_voxel(pts[i], inv_dx))) chunks[c].emplace_back(pts[i].x(), pts[i].y(), pts[i].z());
    });
    std::size_t total = 0;
    for (const auto& c : chunks) total += c.size();
    kept.reserve(total);
    for (const auto& c : chunks) kept.insert(kept.end(), c.begin(), c.end());
  }
  st.rasterized = kept.size();
  if (stats) *stats = st;

  SphereList list{&kept, radius};
  openvdb::tools::ParticlesToLevelSet<FloatGrid> raster(*grid);
  raster.setRmin(kMinRadiusVoxels - 1e-6);  // R was checked above; keep 1.5 exactly (1.4999999 in floating point) usable
  raster.rasterizeSpheres(list, radius);
  raster.finalize(/*prune=*/true);

  // Between the surface and the buried core the union-of-spheres value min(|x - c| - r) stays above -r, so
  // voxels there would all remain "in the band": keep only those near a sign change; the zero level set is
  // untouched.
  {
    MaskTree::Ptr keep = band_around_sign_changes(grid->tree(), kHalfWidth + 1);
    const float bg = grid->background();
    openvdb::tree::LeafManager<FloatGrid::TreeType> leaves(grid->tree());
    leaves.foreach([&](FloatGrid::TreeType::LeafNodeType& leaf, std::size_t) {
      openvdb::tree::ValueAccessor<const MaskTree> in_band(*keep);
      // Clamped values (|v| = background) carry no distance; deactivating them also makes the active set
      // independent of the order in which threads' grids were united.
      for (auto it = leaf.beginValueOn(); it; ++it)
        if (!(std::abs(*it) < bg) || !in_band.isValueOn(it.getCoord())) {
          it.setValue(*it < 0 ? -bg : bg);
          it.setValueOff();
        }
    });
    openvdb::tools::pruneLevelSet(grid->tree());
  }
  // Widen the band to kHalfWidth voxels: only its topology and signs matter, since fast sweeping below computes
  // every value again from the voxels next to a sign change, and those keep their rasterized values. (This is
  // LevelSetTracker::resize without its re-normalisation of the new voxels, which only changed values that are
  // overwritten: the result is the same voxel for voxel.)
  openvdb::tools::dilateActiveValues(grid->tree(), kHalfWidth - kRasterHalfWidth, openvdb::tools::NN_FACE,
                                     openvdb::tools::IGNORE_TILES);
  openvdb::tools::changeLevelSetBackground(grid->tree(), float(kHalfWidth * dx));
  // Inside, min(|x - c| - r) understates the depth (|grad| < 1), so an offset would move the surface by more
  // than asked and the flat-block calibration would not carry over. Solve the Eikonal equation in the band
  // (fast sweeping, Zhao 2005): a true signed distance with the same zero crossing.
  return to_signed_distance(*grid);
}

FloatGrid::Ptr to_signed_distance(const FloatGrid& approx) {
  if (approx.empty()) return approx.deepCopy();
  const float bg = approx.background();
  FloatGrid::Ptr sdf = openvdb::tools::sdfToSdf(approx, 0.0f, 1);
  // Values that came out beyond the band become inactive inside/outside values, as in any narrow band.
  openvdb::tree::LeafManager<FloatGrid::TreeType> leaves(sdf->tree());
  leaves.foreach([&](FloatGrid::TreeType::LeafNodeType& leaf, std::size_t) {
    for (auto it = leaf.beginValueOn(); it; ++it)
      if (!(std::abs(*it) < bg)) {
        it.setValue(*it < 0 ? -bg : bg);
        it.setValueOff();
      }
  });
  sdf->setTransform(approx.transform().copy());
  sdf->setGridClass(openvdb::GRID_LEVEL_SET);
  openvdb::tools::changeLevelSetBackground(sdf->tree(), bg);
  openvdb::tools::pruneLevelSet(sdf->tree());
  return sdf;
}

namespace {
int iterations_for(double time_l0sq, double l0, double dx, double dt_in_dx2) {
  // One LevelSetFilter iteration advances the flow by dt = dt_in_dx2 * dx^2.
  const double t = time_l0sq * l0 * l0;
  return std::max(1, static_cast<int>(std::lround(t / (dt_in_dx2 * dx * dx))));
}
int width_for(double width_l0, double l0, double dx) {
  return std::max(1, static_cast<int>(std::lround(width_l0 * l0 / dx)));
}
using Filter = openvdb::tools::LevelSetFilter<FloatGrid>;
// The zero crossing must stay inside the band while it moves: steps of at most one voxel, each followed by
// the filter's re-normalisation. (One filter object per grid: a tracker caches the grid's leaf array.)
void offset_steps(Filter& f, double distance, double dx) {
  const int steps = std::max(1, static_cast<int>(std::ceil(std::abs(distance) / dx - 1e-9)));
  for (int i = 0; i < steps; ++i) f.offset(static_cast<float>(-distance / steps));
}
}  // namespace

double flow_time(const FilterOp& op, double l0, double dx) {
  switch (op.kind) {
    case FilterOp::Kind::MeanCurvature: return iterations_for(op.amount, l0, dx, 1.0 / 3.0) * dx * dx / 3.0;
    case FilterOp::Kind::Laplacian: return iterations_for(op.amount, l0, dx, 1.0 / 6.0) * dx * dx / 6.0;
    default: return 0.0;
  }
}

void apply_filters(FloatGrid& grid, const std::vector<FilterOp>& ops, double l0, Renormalization renorm) {
  if (grid.empty()) return;
  const double dx = grid.voxelSize()[0];
  Filter f(grid);
  set_renormalization(f, renorm);
  for (const FilterOp& op : ops) {
    switch (op.kind) {
      case FilterOp::Kind::Dilate: offset_steps(f, op.amount * l0, dx); break;
      case FilterOp::Kind::Erode: offset_steps(f, -op.amount * l0, dx); break;
      case FilterOp::Kind::MeanCurvature:  // LevelSetFilter: dt = dx^2 / 3
        for (int i = iterations_for(op.amount, l0, dx, 1.0 / 3.0); i > 0; --i) f.meanCurvature();
        break;
      case FilterOp::Kind::Laplacian:  // dt = dx^2 / 6
        for (int i = iterations_for(op.amount, l0, dx, 1.0 / 6.0); i > 0; --i) f.laplacian();
        break;
      case FilterOp::Kind::Gaussian: f.gaussian(width_for(op.amount, l0, dx)); break;
      case FilterOp::Kind::Mean: f.mean(width_for(op.amount, l0, dx)); break;
      case FilterOp::Kind::Median: f.median(width_for(op.amount, l0, dx)); break;
    }
  }
}

void dilate_level_set(FloatGrid& grid, double distance, Renormalization renorm) {
  if (grid.empty() || distance == 0.0) return;
  Filter f(grid);
  set_renormalization(f, renorm);
  offset_steps(f, distance, grid.voxelSize()[0]);
}

double zero_crossing_height(const FloatGrid& grid, double x, double z, double y0, double y1) {
  openvdb::tools::GridSampler<FloatGrid, openvdb::tools::BoxSampler> s(grid);
  auto phi = [&](double y) { return s.wsSample(openvdb::Vec3d(x, y, z)); };
  const double step = 0.25 * grid.voxelSize()[0];
  double ya = y0, fa = phi(ya);
  for (double yb = y0 + step; yb <= y1 + 1e-12; yb += step) {
    const double fb = phi(yb);
    if (fa < 0 && fb >= 0) {
      for (int it = 0; it < 40; ++it) {  // bisection: the trilinear interpolant is monotone enough on a voxel
        const double ym = 0.5 * (ya + yb), fm = phi(ym);
        (fm < 0 ? ya : yb) = ym;
      }
      return 0.5 * (ya + yb);
    }
    ya = yb;
    fa = fb;
  }
  return std::nan("");
}

void clip_to_slab(FloatGrid& grid, double half_depth) {
  if (grid.empty()) return;
  const double dx = grid.voxelSize()[0];
  openvdb::CoordBBox ib = grid.evalActiveVoxelBoundingBox();
  const openvdb::Vec3d lo = grid.indexToWorld(ib.min()), hi = grid.indexToWorld(ib.max());
  const double pad = (kHalfWidth + 2) * dx;  // the box's side faces stay outside the material's band
  const openvdb::math::BBox<openvdb::Vec3s> box(
      openvdb::Vec3s(float(lo.x() - pad), float(lo.y() - pad), float(-half_depth)),
      openvdb::Vec3s(float(hi.x() + pad), float(hi.y() + pad), float(half_depth)));
  FloatGrid::Ptr slab = openvdb::tools::createLevelSetBox<FloatGrid>(box, grid.transform(), float(kHalfWidth));
  openvdb::tools::csgIntersection(grid, *slab);
}

}  // namespace mpsfx::surface
