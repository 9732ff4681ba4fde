#include "surface/marching_cubes.h"

#include <bit>
#include <stdexcept>

#include <openvdb/tools/Morphology.h>
#include <openvdb/tree/LeafManager.h>
#include <tbb/parallel_for.h>

namespace mpsfx::surface {

namespace {

MarchingCubesTable build_table() {
  MarchingCubesTable t;
  // Edges: 4 per axis; edge id = 4 * axis + (index of the other two bits).
  for (int axis = 0; axis < 3; ++axis)
    for (int k = 0; k < 4; ++k) {
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      const int c0 = ((k & 1) << a) | (((k >> 1) & 1) << b);
      t.edge_corner[4 * axis + k] = {c0, c0 | (1 << axis)};
      t.edge_axis[4 * axis + k] = axis;
    }
  auto edge_between = [&](int c0, int c1) {
    for (int e = 0; e < 12; ++e)
      if ((t.edge_corner[e][0] == c0 && t.edge_corner[e][1] == c1) || (t.edge_corner[e][0] == c1 && t.edge_corner[e][1] == c0))
        return e;
    throw std::logic_error("marching cubes: corners are not adjacent");
  };
  // The faces' corners in counter-clockwise order seen from outside the cube.
  std::array<std::array<int, 4>, 6> faces;
  for (int k = 0; k < 3; ++k)
    for (int s = 0; s < 2; ++s) {
      const int i = (k + 1) % 3, j = (k + 2) % 3;  // e_i x e_j = e_k
      auto corner = [&](int u, int v) { return (s << k) | (u << i) | (v << j); };
      std::array<int, 4> ccw_from_plus_k = {corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)};
      if (s == 0) std::swap(ccw_from_plus_k[1], ccw_from_plus_k[3]);  // seen from -k the order reverses
      faces[2 * k + s] = ccw_from_plus_k;
    }
  // Which faces each edge lies on, to keep fan diagonals off the cube's faces (see below).
  auto share_face = [&](int e0, int e1) {
    for (const auto& f : faces) {
      int hits = 0;
      for (int m = 0; m < 4; ++m) {
        const int e = edge_between(f[m], f[(m + 1) % 4]);
        hits += (e == e0) + (e == e1);
      }
      if (hits == 2) return true;
    }
    return false;
  };

  for (int cfg = 0; cfg < 256; ++cfg) {
    auto inside = [&](int c) { return (cfg >> c) & 1; };
    std::array<int, 12> next;
    next.fill(-1);
    for (const auto& f : faces) {
      // Walking counter-clockwise, a segment runs from the crossing that enters a run of inside corners to the
      // crossing that leaves it; diagonal inside corners are separate runs (kept apart).
      for (int m = 0; m < 4; ++m) {
        if (!inside(f[m])) continue;
        const int prev = f[(m + 3) % 4], here = f[m];
        if (inside(prev)) continue;  // not the start of a run
        int last = m;
        while (inside(f[(last + 1) % 4]) && (last + 1) % 4 != m) last = (last + 1) % 4;
        if ((last + 1) % 4 == m) break;  // all four inside: no crossing on this face
        const int enter = edge_between(prev, here);
        const int leave = edge_between(f[last], f[(last + 1) % 4]);
        next[enter] = leave;
      }
    }
    std::array<bool, 12> used{};
    for (int start = 0; start < 12; ++start) {
      if (next[start] < 0 || used[start]) continue;
      std::vector<int> loop;
      for (int e = start; !used[e]; e = next[e]) {
        used[e] = true;
        loop.push_back(e);
        if (next[e] < 0) throw std::logic_error("marching cubes: open loop");
      }
      // Fan from an apex whose diagonals do not join two vertices of one face: such a diagonal could also be
      // the neighbouring cube's diagonal, and the edge would then have four triangles.
      const int n = static_cast<int>(loop.size());
      int apex = -1;
      for (int a = 0; a < n && apex < 0; ++a) {
        bool ok = true;
        for (int i = 2; i < n - 1 && ok; ++i) ok = !share_face(loop[a], loop[(a + i) % n]);
        if (ok) apex = a;
      }
      if (apex < 0) throw std::logic_error("marching cubes: no safe fan apex");
      for (int i = 1; i + 1 < n; ++i)
        t.triangles[cfg].push_back({std::uint8_t(loop[apex]), std::uint8_t(loop[(apex + i) % n]),
                                    std::uint8_t(loop[(apex + i + 1) % n])});
    }
  }
  return t;
}

using Tree = FloatGrid::TreeType;
using MaskTree = openvdb::MaskTree;
using openvdb::Coord;

}  // namespace

const MarchingCubesTable& marching_cubes_table() {
  static const MarchingCubesTable table = build_table();  // immutable after first use (thread-safe init)
  return table;
}

TriangleMesh marching_cubes(const FloatGrid& field) {
  ensure_openvdb_initialized();
  TriangleMesh mesh;
  if (field.empty()) return mesh;
  if (!(field.background() > 0)) throw std::invalid_argument("marching_cubes: the field's background must be positive");
  const MarchingCubesTable& T = marching_cubes_table();
  const Tree& tree = field.tree();

  // Cube min corners: every active voxel and its 26 neighbours (an edge whose lower end is inactive can still
  // cross if its upper end is active and negative).
  MaskTree cubes(tree, false, openvdb::TopologyCopy());
  openvdb::tools::dilateActiveValues(cubes, 1, openvdb::tools::NN_FACE_EDGE_VERTEX, openvdb::tools::IGNORE_TILES);
  openvdb::tree::LeafManager<MaskTree> leaves(cubes);
  const std::size_t L = leaves.leafCount();

  // Pass 1: the crossing edges each voxel owns (edges to +x, +y, +z), their vertices, per leaf in voxel order.
  std::vector<std::vector<Eigen::Vector3f>> leaf_vertices(L);
  openvdb::Int64Tree index_tree(cubes, std::int64_t(-1), openvdb::TopologyCopy());  // voxel -> first*8 + mask
  openvdb::tree::LeafManager<openvdb::Int64Tree> index_leaves(index_tree);
  std::vector<std::uint32_t> leaf_count(L, 0);
  const double dx = field.voxelSize()[0];
  const Coord axes[3] = {Coord(1, 0, 0), Coord(0, 1, 0), Coord(0, 0, 1)};
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, L, 8), [&](const tbb::blocked_range<std::size_t>& r) {
    openvdb::tree::ValueAccessor<const Tree> acc(tree);
    for (std::size_t l = r.begin(); l < r.end(); ++l) {
      const auto& mleaf = leaves.leaf(l);
      auto* ileaf = index_tree.probeLeaf(mleaf.origin());
      std::vector<Eigen::Vector3f>& verts = leaf_vertices[l];
      for (auto it = mleaf.cbeginValueOn(); it; ++it) {
        const Coord c = it.getCoord();
        const float v0 = acc.getValue(c);
        int bits = 0;
        const std::int64_t first = static_cast<std::int64_t>(verts.size());
        for (int a = 0; a < 3; ++a) {
          const float v1 = acc.getValue(c + axes[a]);
          if ((v0 < 0) == (v1 < 0)) continue;
          bits |= 1 << a;
          const double t = double(v0) / (double(v0) - double(v1));
          Eigen::Vector3d p(c.x(), c.y(), c.z());
          p[a] += t;
          verts.push_back((p * dx).cast<float>());
        }
        ileaf->setValueOnly(it.pos(), bits ? first * 8 + bits : -1);
      }
      leaf_count[l] = static_cast<std::uint32_t>(verts.size());
    }
  });
  std::vector<std::uint64_t> leaf_base(L + 1, 0);
  for (std::size_t l = 0; l < L; ++l) leaf_base[l + 1] = leaf_base[l] + leaf_count[l];
  if (leaf_base[L] >= std::uint64_t(UINT32_MAX)) throw std::length_error("marching_cubes: more than 2^32 vertices");
  // Make the indices global (leaf base added), so pass 2 needs no leaf lookup.
  tbb::parallel_for(std::size_t(0), L, [&](std::size_t l) {
    auto* ileaf = index_tree.probeLeaf(leaves.leaf(l).origin());
    for (auto it = ileaf->beginValueOn(); it; ++it)
      if (*it >= 0) it.setValue(*it + std::int64_t(leaf_base[l]) * 8);
  });

  // Pass 2: triangles of each cube, per leaf.
  std::vector<std::vector<std::array<std::uint32_t, 3>>> leaf_tris(L);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, L, 8), [&](const tbb::blocked_range<std::size_t>& r) {
    openvdb::tree::ValueAccessor<const Tree> acc(tree);
    openvdb::tree::ValueAccessor<const openvdb::Int64Tree> idx(index_tree);
    for (std::size_t l = r.begin(); l < r.end(); ++l) {
      const auto& mleaf = leaves.leaf(l);
      auto& tris = leaf_tris[l];
      for (auto it = mleaf.cbeginValueOn(); it; ++it) {
        const Coord c = it.getCoord();
        int cfg = 0;
        for (int k = 0; k < 8; ++k)
          if (acc.getValue(c.offsetBy(k & 1, (k >> 1) & 1, (k >> 2) & 1)) < 0) cfg |= 1 << k;
        const auto& case_tris = T.triangles[cfg];
        if (case_tris.empty()) continue;
        auto vertex = [&](int e) {
          const int c0 = T.edge_corner[e][0], axis = T.edge_axis[e];
          const Coord owner = c.offsetBy(c0 & 1, (c0 >> 1) & 1, (c0 >> 2) & 1);
          const std::int64_t code = idx.getValue(owner);
          const int bits = int(code & 7);
          return static_cast<std::uint32_t>((code >> 3) + std::popcount(unsigned(bits & ((1 << axis) - 1))));
        };
        for (const auto& t : case_tris) tris.push_back({vertex(t[0]), vertex(t[1]), vertex(t[2])});
      }
    }
  });

  mesh.positions.reserve(leaf_base[L]);
  for (auto& v : leaf_vertices) mesh.positions.insert(mesh.positions.end(), v.begin(), v.end());
  std::size_t nt = 0;
  for (auto& t : leaf_tris) nt += t.size();
  mesh.triangles.reserve(nt);
  for (auto& t : leaf_tris) mesh.triangles.insert(mesh.triangles.end(), t.begin(), t.end());
  mesh.compute_vertex_normals();
  return mesh;
}

}  // namespace mpsfx::surface
