#include "surface/mesh.h"

#include <Eigen/Geometry>
#include <Eigen/LU>

namespace mpsfx::surface {

void TriangleMesh::compute_vertex_normals() {
  std::vector<Eigen::Vector3d> acc(positions.size(), Eigen::Vector3d::Zero());
  for (const auto& t : triangles) {
    const Eigen::Vector3d a = positions[t[0]].cast<double>(), b = positions[t[1]].cast<double>(),
                          c = positions[t[2]].cast<double>();
    const Eigen::Vector3d n = (b - a).cross(c - a);  // |n| = 2 * area: area weighting for free
    for (int k = 0; k < 3; ++k) acc[t[k]] += n;
  }
  normals.resize(positions.size());
  for (std::size_t i = 0; i < acc.size(); ++i) {
    const double len = acc[i].norm();
    normals[i] = len > 0 ? Eigen::Vector3f((acc[i] / len).cast<float>()) : Eigen::Vector3f::Zero();
  }
}

void TriangleMesh::append(const TriangleMesh& other) {
  const bool keep_normals = normals.size() == positions.size() && other.normals.size() == other.positions.size();
  const auto base = static_cast<std::uint32_t>(positions.size());
  positions.insert(positions.end(), other.positions.begin(), other.positions.end());
  if (keep_normals) normals.insert(normals.end(), other.normals.begin(), other.normals.end());
  else normals.clear();
  triangles.reserve(triangles.size() + other.triangles.size());
  for (const auto& t : other.triangles) triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
}

void TriangleMesh::transform(const Eigen::Matrix4d& m) {
  const Eigen::Matrix3d a = m.topLeftCorner<3, 3>();
  const Eigen::Vector3d b = m.topRightCorner<3, 1>();
  const Eigen::Matrix3d nt = a.inverse().transpose();
  for (auto& p : positions) p = (a * p.cast<double>() + b).cast<float>();
  for (auto& n : normals) {
    const Eigen::Vector3d v = nt * n.cast<double>();
    const double len = v.norm();
    n = len > 0 ? Eigen::Vector3f((v / len).cast<float>()) : Eigen::Vector3f::Zero();
  }
  if (a.determinant() < 0)
    for (auto& t : triangles) std::swap(t[1], t[2]);
}

void TriangleMesh::remove_unreferenced_and_degenerate() {
  std::vector<std::array<std::uint32_t, 3>> kept;
  kept.reserve(triangles.size());
  for (const auto& t : triangles)
    if (t[0] != t[1] && t[1] != t[2] && t[0] != t[2]) kept.push_back(t);
  constexpr std::uint32_t unused = ~std::uint32_t(0);
  std::vector<std::uint32_t> remap(positions.size(), unused);
  std::uint32_t next = 0;
  for (auto& t : kept)
    for (auto& v : t) {
      if (remap[v] == unused) remap[v] = next++;
      v = remap[v];
    }
  const bool has_normals = normals.size() == positions.size();
  std::vector<Eigen::Vector3f> p(next), n(has_normals ? next : 0);
  for (std::size_t i = 0; i < remap.size(); ++i)
    if (remap[i] != unused) {
      p[remap[i]] = positions[i];
      if (has_normals) n[remap[i]] = normals[i];
    }
  positions = std::move(p);
  normals = std::move(n);
  triangles = std::move(kept);
}

}  // namespace mpsfx::surface
