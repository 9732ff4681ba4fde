#include "surface/mesh_measure.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <vector>

#include <Eigen/Geometry>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

namespace mpsfx::surface {

namespace {
Eigen::Vector3d P(const TriangleMesh& m, std::uint32_t i) { return m.positions[i].cast<double>(); }
}  // namespace

double enclosed_volume(const TriangleMesh& m) {
  double v = 0.0;
  for (const auto& t : m.triangles) v += P(m, t[0]).dot(P(m, t[1]).cross(P(m, t[2])));
  return v / 6.0;
}

double surface_area(const TriangleMesh& m) {
  double a = 0.0;
  for (const auto& t : m.triangles) a += (P(m, t[1]) - P(m, t[0])).cross(P(m, t[2]) - P(m, t[0])).norm();
  return 0.5 * a;
}

TopologyReport check_topology(const TriangleMesh& m) {
  TopologyReport r;
  // key: (min, max) vertex pair; value: uses in the min->max direction and in the max->min direction.
  struct Uses { std::uint32_t forward = 0, backward = 0; };
  std::unordered_map<std::uint64_t, Uses> edges;
  edges.reserve(m.triangles.size() * 2);
  std::vector<char> referenced(m.positions.size(), 0);
  for (const auto& t : m.triangles) {
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      ++r.degenerate_triangles;
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[k], b = t[(k + 1) % 3];
      referenced[a] = 1;
      const std::uint64_t key = (std::uint64_t(std::min(a, b)) << 32) | std::max(a, b);
      Uses& u = edges[key];
      (a < b ? u.forward : u.backward)++;
    }
  }
  r.edges = edges.size();
  for (const auto& [key, u] : edges) {
    const std::uint32_t n = u.forward + u.backward;
    if (n == 1) ++r.boundary_edges;
    else if (n > 2) ++r.nonmanifold_edges;
    else if (u.forward != 1) ++r.misoriented_edges;
  }
  const long v = static_cast<long>(std::count(referenced.begin(), referenced.end(), 1));
  r.euler_characteristic = v - static_cast<long>(r.edges) + static_cast<long>(m.triangles.size() - r.degenerate_triangles);
  return r;
}

TriangleMesh weld_vertices(const TriangleMesh& m, float tolerance) {
  // Snap to a grid of cell `tolerance` and look in the 27 neighbouring cells, so any two points closer than
  // the tolerance meet (and chains merge into their first representative).
  const double h = std::max(tolerance, 1e-30f);
  auto cell = [&](const Eigen::Vector3f& p) {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() / h)), static_cast<int>(std::floor(p.y() / h)),
                           static_cast<int>(std::floor(p.z() / h)));
  };
  auto key = [](const Eigen::Vector3i& c) {
    return (std::uint64_t(std::uint32_t(c.x()) & 0x1FFFFF) << 42) | (std::uint64_t(std::uint32_t(c.y()) & 0x1FFFFF) << 21) |
           (std::uint64_t(std::uint32_t(c.z()) & 0x1FFFFF));
  };
  std::unordered_multimap<std::uint64_t, std::uint32_t> grid;
  TriangleMesh out;
  std::vector<std::uint32_t> remap(m.positions.size());
  for (std::uint32_t i = 0; i < m.positions.size(); ++i) {
    const Eigen::Vector3f& p = m.positions[i];
    const Eigen::Vector3i c = cell(p);
    std::uint32_t found = ~0u;
    for (int dx = -1; dx <= 1 && found == ~0u; ++dx)
      for (int dy = -1; dy <= 1 && found == ~0u; ++dy)
        for (int dz = -1; dz <= 1 && found == ~0u; ++dz) {
          auto range = grid.equal_range(key(c + Eigen::Vector3i(dx, dy, dz)));
          for (auto it = range.first; it != range.second; ++it)
            if ((out.positions[it->second] - p).norm() <= tolerance) { found = it->second; break; }
        }
    if (found == ~0u) {
      found = static_cast<std::uint32_t>(out.positions.size());
      out.positions.push_back(p);
      grid.emplace(key(c), found);
    }
    remap[i] = found;
  }
  for (const auto& t : m.triangles) out.triangles.push_back({remap[t[0]], remap[t[1]], remap[t[2]]});
  if (m.normals.size() == m.positions.size()) out.compute_vertex_normals();
  return out;
}

double point_triangle_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                               const Eigen::Vector3d& c) {
  // Closest point by Voronoi regions of the triangle's vertices, edges and face.
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return ap.norm();
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return bp.norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + ab * (d1 / (d1 - d3)))).norm();
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return cp.norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + ac * (d2 / (d2 - d6)))).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return (p - (b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))))).norm();
  const double denom = 1.0 / (va + vb + vc);
  return (p - (a + ab * (vb * denom) + ac * (vc * denom))).norm();
}

namespace {

// Uniform grid over a mesh's triangles (each triangle listed in every cell its bounding box touches), queried by
// expanding shells of cells until the best distance found is below the distance to the next shell.
class TriangleGrid {
public:
  explicit TriangleGrid(const TriangleMesh& m) : m_(m) {
    box_ = bounding_box(m);
    const Eigen::Vector3d ext = (box_.max - box_.min).cwiseMax(1e-12);
    // About two triangles per cell on a surface: cells ~ sqrt(area / triangles) across.
    const double area = std::max(surface_area(m), 1e-30);
    h_ = std::max(std::sqrt(2.0 * area / std::max<std::size_t>(m.triangles.size(), 1)), ext.maxCoeff() / 512.0);
    for (int k = 0; k < 3; ++k) n_[k] = std::max(1, static_cast<int>(std::ceil(ext[k] / h_)));
    std::unordered_map<std::int64_t, std::vector<std::uint32_t>> cells;
    for (std::uint32_t t = 0; t < m.triangles.size(); ++t) {
      Eigen::Vector3d lo = P(m, m.triangles[t][0]), hi = lo;
      for (int k = 1; k < 3; ++k) {
        lo = lo.cwiseMin(P(m, m.triangles[t][k]));
        hi = hi.cwiseMax(P(m, m.triangles[t][k]));
      }
      const Eigen::Vector3i a = index(lo), b = index(hi);
      for (int i = a.x(); i <= b.x(); ++i)
        for (int j = a.y(); j <= b.y(); ++j)
          for (int k = a.z(); k <= b.z(); ++k) cells[key(i, j, k)].push_back(t);
    }
    cells_ = std::move(cells);
  }

  double distance(const Eigen::Vector3d& p) const {
    if (m_.triangles.empty()) return std::numeric_limits<double>::infinity();
    const Eigen::Vector3i c = index(p);
    double best = std::numeric_limits<double>::infinity();
    const int max_ring = n_.maxCoeff() + 1;
    for (int ring = 0; ring <= max_ring; ++ring) {
      // Cells on ring r are at least (r - 1) h from p's cell, and p's cell (clamped for a point outside the box)
      // contains p's projection onto the box, which is no farther from any triangle than p is.
      if (ring > 0 && best <= (ring - 1) * h_) break;
      for (int i = c.x() - ring; i <= c.x() + ring; ++i)
        for (int j = c.y() - ring; j <= c.y() + ring; ++j)
          for (int k = c.z() - ring; k <= c.z() + ring; ++k) {
            if (std::max({std::abs(i - c.x()), std::abs(j - c.y()), std::abs(k - c.z())}) != ring) continue;
            auto it = cells_.find(key(i, j, k));
            if (it == cells_.end()) continue;
            for (std::uint32_t t : it->second) {
              const auto& tri = m_.triangles[t];
              best = std::min(best, point_triangle_distance(p, P(m_, tri[0]), P(m_, tri[1]), P(m_, tri[2])));
            }
          }
    }
    return best;
  }

private:
  Eigen::Vector3i index(const Eigen::Vector3d& p) const {
    Eigen::Vector3i c;
    for (int k = 0; k < 3; ++k)
      c[k] = std::clamp(static_cast<int>(std::floor((p[k] - box_.min[k]) / h_)), 0, n_[k] - 1);
    return c;
  }
  static std::int64_t key(int i, int j, int k) {
    return (std::int64_t(i) << 42) ^ (std::int64_t(j) << 21) ^ std::int64_t(k);
  }
  const TriangleMesh& m_;
  Box3 box_;
  double h_ = 1.0;
  Eigen::Vector3i n_;
  std::unordered_map<std::int64_t, std::vector<std::uint32_t>> cells_;
};

double one_sided(const TriangleMesh& from, const TriangleGrid& to) {
  return tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, from.positions.size(), 1024), 0.0,
      [&](const tbb::blocked_range<std::size_t>& r, double acc) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) acc = std::max(acc, to.distance(P(from, i)));
        return acc;
      },
      [](double a, double b) { return std::max(a, b); });
}

}  // namespace

double hausdorff_distance(const TriangleMesh& a, const TriangleMesh& b) {
  if (a.triangles.empty() && b.triangles.empty()) return 0.0;
  if (a.triangles.empty() || b.triangles.empty()) return std::numeric_limits<double>::infinity();
  const TriangleGrid ga(a), gb(b);
  return std::max(one_sided(a, gb), one_sided(b, ga));
}

Box3 bounding_box(const TriangleMesh& m) {
  Box3 b;
  for (const auto& p : m.positions) {
    b.min = b.min.cwiseMin(p.cast<double>());
    b.max = b.max.cwiseMax(p.cast<double>());
  }
  return b;
}

}  // namespace mpsfx::surface
