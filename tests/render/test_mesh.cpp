// Mesh files: PLY (own reader) and OBJ/STL (Assimp), every broken file an error naming it; analytic shapes closed
// and outward-facing (signed volumes against the exact ones).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <numbers>

#include "fixtures.h"
#include "render/mesh.h"
#include "sim/util/error.h"

using namespace mpsfx;
using namespace mpsfx::render;
using mpsfx::render::test::TempDir;

namespace {

// Divergence theorem: volume enclosed by an outward-oriented closed triangle mesh.
double signed_volume(const TriMesh& m) {
  double v = 0.0;
  for (const auto& t : m.triangles)
    v += m.positions[t[0]].cast<double>().dot(m.positions[t[1]].cast<double>().cross(m.positions[t[2]].cast<double>())) / 6.0;
  return v;
}

// Every edge (by vertex position) used exactly once in each direction: closed and consistently wound.
bool closed_and_consistent(const TriMesh& m) {
  auto key = [](const Eigen::Vector3f& p) { return std::array<float, 3>{p.x(), p.y(), p.z()}; };
  std::map<std::pair<std::array<float, 3>, std::array<float, 3>>, int> edges;
  for (const auto& t : m.triangles)
    for (int i = 0; i < 3; ++i) ++edges[{key(m.positions[t[i]]), key(m.positions[t[(i + 1) % 3]])}];
  for (const auto& [e, n] : edges) {
    if (n != 1) return false;
    auto it = edges.find({e.second, e.first});
    if (it == edges.end() || it->second != 1) return false;
  }
  return true;
}

void write_text(const std::filesystem::path& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary);
  out << s;
}

std::string error_of(const std::filesystem::path& p) {
  try {
    load_mesh(p);
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), p.string());
    return e.what();
  }
  ADD_FAILURE() << p << " loaded without an error";
  return {};
}

}  // namespace

TEST(Mesh, AnalyticShapesAreClosedAndOutward) {
  const TriMesh box = make_box({0, 0, 0}, {1, 2, 3});
  EXPECT_TRUE(closed_and_consistent(box));
  EXPECT_NEAR(signed_volume(box), 6.0, 1e-5);
  const TriMesh sphere = make_sphere({1, 2, 3}, 0.5f, 64, 128);
  EXPECT_TRUE(closed_and_consistent(sphere));
  // An inscribed polyhedron: slightly less than 4/3 pi r^3, converging as O(1/n^2).
  const double exact = 4.0 / 3.0 * std::numbers::pi * 0.125;
  EXPECT_LT(signed_volume(sphere), exact);
  EXPECT_NEAR(signed_volume(sphere), exact, 2e-3 * exact);
  for (std::size_t i = 0; i < sphere.positions.size(); ++i)
    EXPECT_NEAR((sphere.positions[i] - Eigen::Vector3f(1, 2, 3)).normalized().dot(sphere.normals[i]), 1.0f, 1e-5f);
  // The tank: outer box minus inner box, open at the top. Its rim meets the walls in T-junctions, so edges do not
  // pair up one to one; the enclosed volume (exact only for a closed, outward surface) says it is closed.
  const TriMesh tank = make_tank({0, 0, 0}, {1, 0.5f, 0.4f}, 0.02f);
  EXPECT_NEAR(signed_volume(tank), 1.04 * 0.52 * 0.44 - 1.0 * 0.5 * 0.4, 1e-5);
}

TEST(Mesh, PlyRoundTripKeepsEverything) {
  TempDir dir("mesh");
  const TriMesh a = make_sphere({0, 0, 0}, 1.0f, 8, 16);
  write_ply(dir.path() / "a.ply", a);
  const TriMesh b = load_mesh(dir.path() / "a.ply");
  ASSERT_EQ(b.positions.size(), a.positions.size());
  ASSERT_EQ(b.triangles, a.triangles);
  for (std::size_t i = 0; i < a.positions.size(); ++i) {
    EXPECT_EQ(b.positions[i], a.positions[i]);
    EXPECT_NEAR((b.normals[i] - a.normals[i]).norm(), 0.0f, 1e-6f);
  }
}

TEST(Mesh, AsciiPlyWithPolygonsAndNoNormals) {
  TempDir dir("mesh_ascii");
  write_text(dir.path() / "q.ply",
             "ply\nformat ascii 1.0\ncomment a unit square as one quad\nelement vertex 4\nproperty double x\n"
             "property double y\nproperty double z\nproperty uchar red\nelement face 1\n"
             "property list uchar uint vertex_index\nend_header\n0 0 0 255\n1 0 0 255\n1 1 0 255\n0 1 0 255\n"
             "4 0 1 2 3\n");
  const TriMesh m = load_mesh(dir.path() / "q.ply");
  ASSERT_EQ(m.triangles.size(), 2u);  // fanned
  for (const auto& n : m.normals) EXPECT_NEAR(n.z(), 1.0f, 1e-6f);  // computed from the winding
}

TEST(Mesh, BrokenPlyFilesAreErrorsNamingTheFile) {
  TempDir dir("mesh_bad");
  const TriMesh a = make_box({0, 0, 0}, {1, 1, 1});
  write_ply(dir.path() / "ok.ply", a);
  const auto size = std::filesystem::file_size(dir.path() / "ok.ply");
  std::filesystem::copy_file(dir.path() / "ok.ply", dir.path() / "cut.ply");
  std::filesystem::resize_file(dir.path() / "cut.ply", size - 7);
  EXPECT_NE(error_of(dir.path() / "cut.ply").find("truncated"), std::string::npos);

  const std::string header = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                             "property float y\nproperty float z\nelement face 1\n"
                             "property list uchar int vertex_indices\nend_header\n";
  write_text(dir.path() / "header_only.ply", header);
  EXPECT_NE(error_of(dir.path() / "header_only.ply").find("truncated"), std::string::npos);

  std::string body = header;
  const float v[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  body.append(reinterpret_cast<const char*>(v), sizeof v);
  const unsigned char count = 3;
  const int idx[3] = {0, 1, 7};
  body.append(reinterpret_cast<const char*>(&count), 1);
  body.append(reinterpret_cast<const char*>(idx), sizeof idx);
  write_text(dir.path() / "bad_index.ply", body);
  EXPECT_NE(error_of(dir.path() / "bad_index.ply").find("out of range"), std::string::npos);

  std::string nan_body = header;
  const float w[9] = {0, 0, 0, std::nanf(""), 0, 0, 0, 1, 0};
  nan_body.append(reinterpret_cast<const char*>(w), sizeof w);
  const int ok_idx[3] = {0, 1, 2};
  nan_body.append(reinterpret_cast<const char*>(&count), 1);
  nan_body.append(reinterpret_cast<const char*>(ok_idx), sizeof ok_idx);
  write_text(dir.path() / "nan.ply", nan_body);
  EXPECT_NE(error_of(dir.path() / "nan.ply").find("non-finite"), std::string::npos);

  write_text(dir.path() / "garbage.ply", "hello world\n");
  EXPECT_NE(error_of(dir.path() / "garbage.ply").find("not a PLY"), std::string::npos);
  write_text(dir.path() / "big_endian.ply", "ply\nformat binary_big_endian 1.0\nend_header\n");
  EXPECT_NE(error_of(dir.path() / "big_endian.ply").find("unsupported"), std::string::npos);
  EXPECT_NE(error_of(dir.path() / "absent.ply").find("does not exist"), std::string::npos);
  write_text(dir.path() / "mesh.xyz", "1 2 3\n");
  EXPECT_NE(error_of(dir.path() / "mesh.xyz").find("unsupported"), std::string::npos);
}

TEST(Mesh, EmptyPlyLoadsAsAnEmptyMesh) {
  TempDir dir("mesh_empty");
  write_ply(dir.path() / "e.ply", TriMesh{});
  EXPECT_TRUE(load_mesh(dir.path() / "e.ply").empty());
  TriMesh points;
  points.positions = {{0, 0, 0}, {1, 0, 0}};
  points.normals = {{0, 1, 0}, {0, 1, 0}};
  write_ply(dir.path() / "p.ply", points);
  EXPECT_TRUE(load_mesh(dir.path() / "p.ply").empty());
}

TEST(Mesh, ObjThroughAssimp) {
  TempDir dir("mesh_obj");
  write_text(dir.path() / "t.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n");
  const TriMesh m = load_mesh(dir.path() / "t.obj");
  EXPECT_EQ(m.triangles.size(), 2u);
  EXPECT_EQ(m.positions.size(), 4u);
  write_text(dir.path() / "bad.obj", "v 0 0 0\nf 1 2 3\n");
  EXPECT_THROW(load_mesh(dir.path() / "bad.obj"), InputError);
}
