// Triangle meshes: measures against closed forms, topology checks, PLY round trips and bad PLY files.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <unistd.h>

#include "sim/util/error.h"
#include "surface/mesh_measure.h"
#include "surface/ply.h"
#include "surface/solids.h"

using namespace mpsfx;
using namespace mpsfx::surface;
namespace fs = std::filesystem;

namespace {

// Octahedron |x| + |y| + |z| = a, shared vertices, counter-clockwise from outside.
TriangleMesh octahedron(float a) {
  TriangleMesh m;
  m.positions = {{a, 0, 0}, {-a, 0, 0}, {0, a, 0}, {0, -a, 0}, {0, 0, a}, {0, 0, -a}};
  m.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  m.compute_vertex_normals();
  return m;
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("mpsfx_test_mesh_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST(MeshMeasure, OctahedronVolumeAreaAndTopology) {
  const float a = 1.5f;
  const TriangleMesh m = octahedron(a);
  EXPECT_NEAR(enclosed_volume(m), 4.0 / 3.0 * a * a * a, 1e-6);
  EXPECT_NEAR(surface_area(m), 4.0 * std::sqrt(3.0) * a * a, 1e-5);
  const TopologyReport t = check_topology(m);
  EXPECT_TRUE(t.closed_manifold());
  EXPECT_EQ(t.edges, 12u);
  EXPECT_EQ(t.euler_characteristic, 2);
  // Vertex normals of a convex shape centred at the origin point away from it.
  for (std::size_t i = 0; i < m.positions.size(); ++i) EXPECT_GT(m.normals[i].dot(m.positions[i]), 0.99f * a);
}

TEST(MeshMeasure, TopologyFindsHolesFlipsAndFins) {
  TriangleMesh hole = octahedron(1);
  hole.triangles.pop_back();
  const auto th = check_topology(hole);
  EXPECT_EQ(th.boundary_edges, 3u);
  EXPECT_FALSE(th.closed_manifold());

  TriangleMesh flipped = octahedron(1);
  std::swap(flipped.triangles[0][1], flipped.triangles[0][2]);
  const auto tf = check_topology(flipped);
  EXPECT_EQ(tf.misoriented_edges, 3u);
  EXPECT_FALSE(tf.closed_manifold());

  TriangleMesh fin = octahedron(1);
  fin.positions.push_back({2, 2, 2});
  fin.triangles.push_back({0, 2, 6});  // a third triangle on edge 0-2
  EXPECT_EQ(check_topology(fin).nonmanifold_edges, 1u);

  TriangleMesh degenerate = octahedron(1);
  degenerate.triangles.push_back({1, 1, 2});
  EXPECT_EQ(check_topology(degenerate).degenerate_triangles, 1u);
}

TEST(MeshMeasure, PointTriangleDistanceMatchesDenseSampling) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)), c(u(rng), u(rng), u(rng));
    const Eigen::Vector3d p(2 * u(rng), 2 * u(rng), 2 * u(rng));
    double best = 1e9;
    const int n = 200;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; i + j <= n; ++j) {
        const Eigen::Vector3d q = a + (b - a) * (double(i) / n) + (c - a) * (double(j) / n);
        best = std::min(best, (p - q).norm());
      }
    const double d = point_triangle_distance(p, a, b, c);
    EXPECT_LE(d, best + 1e-12);
    EXPECT_GE(d, best - 0.02);  // the sampling's own resolution
  }
}

TEST(MeshMeasure, HausdorffOfTranslatedAndScaledShapes) {
  const TriangleMesh a = octahedron(1);
  TriangleMesh b = a;
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t(0, 3) = 0.25;
  b.transform(t);
  // Every vertex of one moved by 0.25 along x; its distance to the other surface is at most that.
  const double h = hausdorff_distance(a, b);
  EXPECT_GT(h, 0.1);
  EXPECT_LE(h, 0.25 + 1e-6);
  TriangleMesh c = a;
  for (auto& p : c.positions) p *= 1.1f;
  // Scaled by 1.1: the vertex (1.1, 0, 0) is nearest to a's vertex (1, 0, 0), 0.1 away; a's vertices are only
  // 0.1/sqrt(3) from c's faces.
  EXPECT_NEAR(hausdorff_distance(a, c), 0.1, 1e-6);
  EXPECT_EQ(hausdorff_distance(TriangleMesh{}, TriangleMesh{}), 0.0);
  EXPECT_TRUE(std::isinf(hausdorff_distance(a, TriangleMesh{})));
}

TEST(MeshMeasure, MirrorTransformKeepsOutsideOut) {
  TriangleMesh m = octahedron(1);
  Eigen::Matrix4d mirror = Eigen::Matrix4d::Identity();
  mirror(0, 0) = -1;
  m.transform(mirror);
  EXPECT_GT(enclosed_volume(m), 0);
  EXPECT_TRUE(check_topology(m).closed_manifold());
}

TEST(Ply, BinaryRoundTripIsExact) {
  const fs::path dir = temp_dir("roundtrip");
  TriangleMesh m = octahedron(0.75f);
  write_ply(dir / "o.ply", m, {"hello", "frame 3"});
  const PlyFile r = read_ply(dir / "o.ply");
  ASSERT_EQ(r.mesh.positions.size(), m.positions.size());
  ASSERT_EQ(r.mesh.triangles.size(), m.triangles.size());
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    EXPECT_EQ(r.mesh.positions[i], m.positions[i]);
    EXPECT_EQ(r.mesh.normals[i], m.normals[i]);
  }
  EXPECT_EQ(r.mesh.triangles, m.triangles);
  EXPECT_EQ(r.comments, (std::vector<std::string>{"hello", "frame 3"}));
  // Nothing but the file: the temporary is gone.
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1u);
  fs::remove_all(dir);
}

TEST(Ply, ReadsAsciiWithExtraProperties) {
  const fs::path dir = temp_dir("ascii");
  std::ofstream(dir / "a.ply") << "ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 3\n"
                                  "property double x\nproperty double y\nproperty double z\nproperty uchar red\n"
                                  "element face 1\nproperty list uchar uint vertex_indices\nend_header\n"
                                  "0 0 0 255\n1 0 0 0\n0 1 0 7\n3 0 1 2\n";
  const PlyFile r = read_ply(dir / "a.ply");
  ASSERT_EQ(r.mesh.positions.size(), 3u);
  EXPECT_EQ(r.mesh.positions[1], Eigen::Vector3f(1, 0, 0));
  EXPECT_TRUE(r.mesh.normals.empty());
  ASSERT_EQ(r.mesh.triangles.size(), 1u);
  EXPECT_NEAR(surface_area(r.mesh), 0.5, 1e-12);
  fs::remove_all(dir);
}

TEST(Ply, BadFilesNameTheFileAndReason) {
  const fs::path dir = temp_dir("bad");
  write_ply(dir / "good.ply", octahedron(1));
  const std::uintmax_t size = fs::file_size(dir / "good.ply");
  fs::copy_file(dir / "good.ply", dir / "cut.ply");
  fs::resize_file(dir / "cut.ply", size - 7);
  std::ofstream(dir / "foreign.ply") << "solid cube\nfacet normal 0 0 1\n";
  std::ofstream(dir / "quads.ply") << "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                                      "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                      "end_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
  std::ofstream(dir / "index.ply") << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                      "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                      "end_header\n0 0 0\n1 0 0\n1 1 0\n3 0 1 9\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"missing.ply", "cannot open"}, {"cut.ply", "truncated"}, {"foreign.ply", "not a PLY file"},
      {"quads.ply", "only triangles"}, {"index.ply", "out of range"}};
  for (const auto& [name, reason] : cases) {
    try {
      read_ply(dir / name);
      ADD_FAILURE() << name << " was accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), (dir / name).string());
      EXPECT_NE(std::string(e.what()).find(reason), std::string::npos) << e.what();
    }
  }
  fs::remove_all(dir);
}

TEST(MeshMeasure, WeldClosesAFlatShadedBox) {
  SolidDef box;
  box.min = {0, 0, 0};
  box.max = {1, 2, 3};
  const TriangleMesh split = solid_mesh(box, 0.1);
  EXPECT_EQ(split.positions.size(), 24u);  // own vertices per face: flat normals
  EXPECT_GT(check_topology(split).boundary_edges, 0u);
  const TriangleMesh welded = weld_vertices(split, 1e-6f);
  EXPECT_EQ(welded.positions.size(), 8u);
  EXPECT_TRUE(check_topology(welded).closed_manifold());
  EXPECT_NEAR(enclosed_volume(welded), 6.0, 1e-9);
}
