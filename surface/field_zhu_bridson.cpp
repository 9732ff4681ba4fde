#include "surface/field_zhu_bridson.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include "surface/grid_ops.h"

namespace mpsfx::surface {

namespace {

using LeafT = FloatGrid::TreeType::LeafNodeType;
constexpr int kLeafDim = static_cast<int>(LeafT::DIM);  // 8

struct LeafKey {
  int x, y, z;
  bool operator==(const LeafKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct LeafKeyHash {
  std::size_t operator()(const LeafKey& k) const {
    return (std::size_t(std::uint32_t(k.x)) * 73856093u) ^ (std::size_t(std::uint32_t(k.y)) * 19349663u) ^
           (std::size_t(std::uint32_t(k.z)) * 83492791u);
  }
};
int floor_div(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

}  // namespace

FloatGrid::Ptr sample_zhu_bridson(const std::vector<Eigen::Vector3f>& pts, double r, double R, double dx) {
  ensure_openvdb_initialized();
  auto grid = FloatGrid::create(static_cast<float>(R));
  grid->setTransform(voxel_transform(dx));
  grid->setGridClass(openvdb::GRID_LEVEL_SET);  // signed, negative inside; not a distance field far away
  if (pts.empty()) return grid;
  check_index_range(pts, dx, R + kLeafDim * dx);
  const double inv_dx = 1.0 / dx, Rv = R * inv_dx, Rv2 = Rv * Rv, inv_Rv2 = 1.0 / Rv2;

  // Bucket the particles by the leaf holding their nearest voxel.
  std::unordered_map<LeafKey, std::vector<std::uint32_t>, LeafKeyHash> buckets;
  std::vector<Eigen::Vector3d> P(pts.size());
  for (std::uint32_t i = 0; i < pts.size(); ++i) {
    P[i] = pts[i].cast<double>() * inv_dx;
    const LeafKey k{floor_div(int(std::lround(P[i].x())), kLeafDim), floor_div(int(std::lround(P[i].y())), kLeafDim),
                    floor_div(int(std::lround(P[i].z())), kLeafDim)};
    buckets[k].push_back(i);
  }
  // A particle reaches voxels within Rv of it, at most m leaves away from its own.
  const int m = static_cast<int>(std::ceil((Rv + 0.5) / kLeafDim));
  std::vector<LeafKey> targets;
  {
    std::unordered_map<LeafKey, char, LeafKeyHash> seen;
    for (const auto& [k, list] : buckets)
      for (int a = -m; a <= m; ++a)
        for (int b = -m; b <= m; ++b)
          for (int c = -m; c <= m; ++c) seen.emplace(LeafKey{k.x + a, k.y + b, k.z + c}, 0);
    targets.reserve(seen.size());
    for (const auto& [k, unused] : seen) targets.push_back(k);
    // Deterministic leaf order (the hash map's is not): results must not depend on the run.
    tbb::parallel_sort(targets.begin(), targets.end(), [](const LeafKey& a, const LeafKey& b) {
      return a.x != b.x ? a.x < b.x : a.y != b.y ? a.y < b.y : a.z < b.z;
    });
  }

  std::vector<LeafT*> leaves(targets.size(), nullptr);
  const float background = grid->background();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, targets.size(), 4), [&](const tbb::blocked_range<std::size_t>& rng) {
    std::vector<double> w(LeafT::SIZE), ox(LeafT::SIZE), oy(LeafT::SIZE), oz(LeafT::SIZE);
    for (std::size_t t = rng.begin(); t < rng.end(); ++t) {
      const LeafKey& key = targets[t];
      const openvdb::Coord origin(key.x * kLeafDim, key.y * kLeafDim, key.z * kLeafDim);
      std::fill(w.begin(), w.end(), 0.0);
      std::fill(ox.begin(), ox.end(), 0.0);
      std::fill(oy.begin(), oy.end(), 0.0);
      std::fill(oz.begin(), oz.end(), 0.0);
      bool any = false;
      for (int a = -m; a <= m; ++a)
        for (int b = -m; b <= m; ++b)
          for (int c = -m; c <= m; ++c) {
            auto it = buckets.find(LeafKey{key.x + a, key.y + b, key.z + c});
            if (it == buckets.end()) continue;
            for (std::uint32_t i : it->second) {
              const Eigen::Vector3d& p = P[i];
              int lo[3], hi[3];
              for (int d = 0; d < 3; ++d) {
                lo[d] = std::max(origin[d], int(std::floor(p[d] - Rv)) + 1);
                hi[d] = std::min(origin[d] + kLeafDim - 1, int(std::ceil(p[d] + Rv)) - 1);
              }
              if (lo[0] > hi[0] || lo[1] > hi[1] || lo[2] > hi[2]) continue;
              for (int x = lo[0]; x <= hi[0]; ++x) {
                const double dxp = p.x() - x;
                for (int y = lo[1]; y <= hi[1]; ++y) {
                  const double dyp = p.y() - y, d2xy = dxp * dxp + dyp * dyp;
                  if (d2xy >= Rv2) continue;
                  const int row = ((x - origin[0]) << 6) | ((y - origin[1]) << 3);
                  for (int z = lo[2]; z <= hi[2]; ++z) {
                    const double dzp = p.z() - z, s = (d2xy + dzp * dzp) * inv_Rv2;
                    if (s >= 1.0) continue;
                    const double q = 1.0 - s, k = q * q * q;
                    const int n = row | (z - origin[2]);
                    w[n] += k;
                    ox[n] += k * dxp;
                    oy[n] += k * dyp;
                    oz[n] += k * dzp;
                    any = true;
                  }
                }
              }
            }
          }
      if (!any) continue;
      auto* leaf = new LeafT(origin, background, false);
      for (openvdb::Index n = 0; n < LeafT::SIZE; ++n) {
        if (w[n] <= 0.0) continue;
        // |x - xbar| in voxels from the weighted mean offset, then to metres.
        const double inv = 1.0 / w[n];
        const double dist = std::sqrt(ox[n] * ox[n] + oy[n] * oy[n] + oz[n] * oz[n]) * inv * dx;
        leaf->setValueOn(n, static_cast<float>(dist - r));
      }
      leaves[t] = leaf;
    }
  });
  FloatGrid::TreeType& tree = grid->tree();
  for (LeafT* leaf : leaves)
    if (leaf) tree.addLeaf(leaf);  // the tree takes ownership
  return grid;
}

double zhu_bridson_at(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& x, double r, double R) {
  double w = 0.0;
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();
  for (const auto& p : pts) {
    const double s = (x - p).squaredNorm() / (R * R);
    if (s >= 1.0) continue;
    const double q = 1.0 - s, k = q * q * q;
    w += k;
    acc += k * p;
  }
  if (w <= 0.0) return std::numeric_limits<double>::infinity();
  return (x - acc / w).norm() - r;
}

}  // namespace mpsfx::surface
