#include "surface/grid_ops.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>
#include <tbb/parallel_reduce.h>

#include <openvdb/tree/LeafManager.h>

namespace mpsfx::surface {

using LeafT = FloatGrid::TreeType::LeafNodeType;

void split_at_interfaces(FloatGrid& phi_m, const std::vector<const FloatGrid*>& originals, float gap) {
  std::vector<const FloatGrid*> others;
  for (const FloatGrid* o : originals)
    if (o && !o->empty() && o != &phi_m) others.push_back(o);
  if (phi_m.empty() || others.empty()) return;
  openvdb::tree::LeafManager<FloatGrid::TreeType> leaves(phi_m.tree());
  leaves.foreach([&](LeafT& leaf, std::size_t) {
    std::vector<openvdb::tree::ValueAccessor<const FloatGrid::TreeType>> acc;
    for (const FloatGrid* o : others) acc.emplace_back(o->tree());
    for (auto it = leaf.beginValueOn(); it; ++it) {
      const float m = *it;
      float claim = m, split = -std::numeric_limits<float>::infinity();
      for (auto& a : acc) {
        const float j = a.getValue(it.getCoord());
        claim = std::min(claim, std::max(m, j) - gap);  // inside m, or in a thin gap next to j
        split = std::max(split, 0.5f * (m - j));        // nearer to m than to j
      }
      const float psi = std::max(claim, split);
      it.setValue(psi);
    }
  });
}

void field_clip_to_slab(FloatGrid& a, double half_depth) {
  if (a.empty()) return;
  const double dx = a.voxelSize()[0];
  openvdb::tree::LeafManager<FloatGrid::TreeType> leaves(a.tree());
  leaves.foreach([&](LeafT& leaf, std::size_t) {
    for (auto it = leaf.beginValueOn(); it; ++it) {
      const double z = it.getCoord().z() * dx;
      it.setValue(std::max(*it, static_cast<float>(std::abs(z) - half_depth)));
    }
  });
}

void check_index_range(const std::vector<Eigen::Vector3f>& pts, double dx, double reach) {
  // The first offending particle (smallest index), so the message does not depend on the threads.
  const std::size_t none = pts.size();
  const double limit = double(1 << 30) * dx - reach;
  const std::size_t bad = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, pts.size(), 1 << 14), none,
      [&](const tbb::blocked_range<std::size_t>& r, std::size_t first) {
        for (std::size_t i = r.begin(); i < r.end() && i < first; ++i)
          if (!pts[i].allFinite() || !(pts[i].cast<double>().cwiseAbs().maxCoeff() < limit)) return i;
        return first;
      },
      [](std::size_t a, std::size_t b) { return std::min(a, b); });
  if (bad == none) return;
  const Eigen::Vector3f& p = pts[bad];
  if (!p.allFinite())
    throw std::invalid_argument(fmt::format("particle {} has a non-finite position ({}, {}, {})", bad, p.x(), p.y(), p.z()));
  throw std::invalid_argument(fmt::format("particle {} at ({}, {}, {}) m lies beyond the grid's index range at a voxel "
                                          "of {:g} m (2^30 voxels from the origin)", bad, p.x(), p.y(), p.z(), dx));
}

}  // namespace mpsfx::surface
