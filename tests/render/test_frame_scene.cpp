// DIR/mesh: file naming, static solids, and the errors and warnings that name the frame.
#include <gtest/gtest.h>

#include <fstream>

#include "fixtures.h"
#include "render/frame_scene.h"
#include "sim/util/error.h"

using namespace mpsfx;
using namespace mpsfx::render;
using namespace mpsfx::render::test;

namespace {
RenderConfig cfg_for(std::vector<std::string> solids = {"tank"}) {
  return config("{}", {{"water", "fluid"}, {"blood", "fluid"}}, std::move(solids));
}
}  // namespace

TEST(MeshDir, ScansNamesFramesAndSolids) {
  TempDir d("meshdir");
  const auto m = d.path() / "mesh";
  std::filesystem::create_directories(m);
  const TriMesh s = make_sphere({0, 0.5f, 0}, 0.2f, 8, 16);
  write_ply(m / "water_0000.ply", s);
  write_ply(m / "water_0001.ply", s);
  write_ply(m / "solid_tank_0000.ply", make_box({-1, 0, -1}, {1, 1, 1}));
  { std::ofstream(m / "notes.txt") << "ignored"; }
  { std::ofstream(m / ".water_0002.tmp123.ply") << "a temporary of an atomic write: ignored"; }
  const MeshDirectory dir = scan_mesh_dir(m);
  EXPECT_EQ(dir.by_frame.size(), 2u);
  EXPECT_TRUE(dir.solids.count("tank"));
  EXPECT_TRUE(dir.fluids.count("water"));
  EXPECT_TRUE(dir.is_static("tank"));
  // Frame 1 gets the static tank too; the floor sits just under the lowest point of the frame's meshes (0.1% of
  // their bounding box diagonal, here sqrt(2^2 + 1 + 2^2) = 3).
  const FrameScene f1 = load_frame(dir, 1, cfg_for());
  ASSERT_EQ(f1.meshes.size(), 2u);
  EXPECT_NEAR(f1.floor_height, -3e-3f, 1e-6f);
  EXPECT_TRUE(f1.warnings.empty());
}

TEST(MeshDir, ErrorsNameTheFrame) {
  TempDir d("meshdir_bad");
  const auto m = d.path() / "mesh";
  std::filesystem::create_directories(m);
  EXPECT_THROW(scan_mesh_dir(d.path() / "absent"), InputError);
  EXPECT_THROW(scan_mesh_dir(m), InputError);  // no mesh files at all
  const TriMesh s = make_sphere({0, 0, 0}, 0.2f, 8, 16);
  write_ply(m / "water_0000.ply", s);
  write_ply(m / "water_0002.ply", s);
  write_ply(m / "blood_0000.ply", s);
  write_ply(m / "blood_0001.ply", s);
  write_ply(m / "blood_0002.ply", s);
  const MeshDirectory dir = scan_mesh_dir(m);
  try {
    load_frame(dir, 1, cfg_for({}));
    FAIL() << "frame 1 lacks water";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), "frame 1");
    EXPECT_NE(e.reason().find("water_0001.ply"), std::string::npos);
  }
  try {
    load_frame(dir, 7, cfg_for({}));
    FAIL() << "frame 7 has nothing";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), "frame 7");
    EXPECT_NE(e.reason().find("0..2"), std::string::npos);
  }
  // A mesh whose material nobody declared.
  write_ply(m / "lava_0000.ply", s);
  try {
    load_frame(scan_mesh_dir(m), 0, cfg_for({}));
    FAIL() << "unknown material accepted";
  } catch (const InputError& e) {
    EXPECT_NE(e.file().find("lava_0000.ply"), std::string::npos);
    EXPECT_EQ(e.where(), "frame 0");
  }
}

TEST(MeshDir, EmptyMeshesAreLeftOutWithAWarning) {
  TempDir d("meshdir_empty");
  const auto m = d.path() / "mesh";
  std::filesystem::create_directories(m);
  write_ply(m / "water_0003.ply", TriMesh{});
  write_ply(m / "blood_0003.ply", make_sphere({0, 0, 0}, 0.2f, 8, 16));
  const FrameScene f = load_frame(scan_mesh_dir(m), 3, cfg_for({}));
  EXPECT_EQ(f.meshes.size(), 1u);
  ASSERT_EQ(f.warnings.size(), 1u);
  EXPECT_NE(f.warnings[0].find("frame 3"), std::string::npos);
  EXPECT_NE(f.warnings[0].find("water_0003.ply"), std::string::npos);
}

TEST(MeshDir, BrokenMeshFileIsAnErrorNamingIt) {
  TempDir d("meshdir_broken");
  const auto m = d.path() / "mesh";
  std::filesystem::create_directories(m);
  { std::ofstream(m / "water_0000.ply") << "ply\nformat ascii 1.0\nelement vertex 3\n"; }
  try {
    load_frame(scan_mesh_dir(m), 0, cfg_for({}));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(e.file().find("water_0000.ply"), std::string::npos);
  }
}
