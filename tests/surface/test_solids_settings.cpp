// Rigid solids emitted from the scene (volumes, closedness, transforms) and the "surface" block's typed keys.
#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/Geometry>

#include "sim/cache/cache.h"
#include "sim/util/error.h"
#include "sim/util/params.h"
#include "surface/mesh_measure.h"
#include "surface/settings.h"
#include "surface/solids.h"

using namespace mpsfx;
using namespace mpsfx::surface;

namespace {

SolidDef def(SolidDef::Shape shape, Eigen::Vector3d lo, Eigen::Vector3d hi, bool open_top, bool extruded) {
  SolidDef s;
  s.name = "w";
  s.shape = shape;
  s.min = lo;
  s.max = hi;
  s.open_top = open_top;
  s.extruded = extruded;
  return s;
}

// Welded (the emitted mesh has its own vertices per face), then checked.
TopologyReport welded_topology(const TriangleMesh& m) { return check_topology(weld_vertices(m, 1e-7f)); }

Params P(const std::string& text) { return Params::from_json(nlohmann::json::parse(text), "scene.json"); }

}  // namespace

TEST(Solids, TanksAndBoxesAreClosedWithTheRightVolume) {
  const double t = 0.1;
  const Eigen::Vector3d lo(0, 0, 0), hi(2, 1, 1.5);
  const double inner = 2 * 1 * 1.5;
  struct Case {
    SolidDef s;
    double volume;
    long euler;
  };
  const std::vector<Case> cases = {
      {def(SolidDef::Shape::Box, lo, hi, true, false), inner, 2},
      // Open tank: walls and floor of thickness t around the inner box, rim flush with the top.
      {def(SolidDef::Shape::Tank, lo, hi, true, false), (2 + 2 * t) * (1 + t) * (1.5 + 2 * t) - inner, 2},
      // Closed tank: a shell with a cavity (two boundary surfaces).
      {def(SolidDef::Shape::Tank, lo, hi, false, false), (2 + 2 * t) * (1 + 2 * t) * (1.5 + 2 * t) - inner, 4},
      // 2D: cross-sections extruded over z in [min.z, max.z] = the slab.
      {def(SolidDef::Shape::Tank, lo, hi, true, true), ((2 + 2 * t) * (1 + t) - 2 * 1) * 1.5, 2},
      {def(SolidDef::Shape::Tank, lo, hi, false, true), ((2 + 2 * t) * (1 + 2 * t) - 2 * 1) * 1.5, 0},  // a tube
      {def(SolidDef::Shape::Box, lo, hi, true, true), inner, 2},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const TriangleMesh m = solid_mesh(cases[i].s, t);
    const TopologyReport r = welded_topology(m);
    EXPECT_TRUE(r.closed_manifold()) << "case " << i;
    EXPECT_EQ(r.euler_characteristic, cases[i].euler) << "case " << i;
    EXPECT_NEAR(enclosed_volume(m), cases[i].volume, 1e-6) << "case " << i;  // float32 positions; > 0: outward
    // Flat faces: every vertex normal is one of the six axis directions, pointing out of the material.
    for (const auto& n : m.normals) EXPECT_NEAR(n.cwiseAbs().maxCoeff(), 1.0f, 1e-6f);
  }
}

TEST(Solids, TransformMovesTheSolidRigidly) {
  const SolidDef s = def(SolidDef::Shape::Tank, {0, 0, 0}, {1, 1, 1}, true, false);
  TriangleMesh m = solid_mesh(s, 0.1);
  const double v = enclosed_volume(m);
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T.topRightCorner<3, 1>() = Eigen::Vector3d(5, -1, 2);
  m.transform(T);
  EXPECT_NEAR(enclosed_volume(m), v, 1e-5);
  // Every vertex moved by T: the inner floor's corner (0, 0, 0) is at the translation.
  bool found = false;
  for (const auto& p : m.positions) found |= (p.cast<double>() - Eigen::Vector3d(5, -1, 2)).norm() < 1e-5;
  EXPECT_TRUE(found);
  EXPECT_TRUE(welded_topology(m).closed_manifold());
}

TEST(Solids, ReadFromTheSceneWalls) {
  const auto scene = nlohmann::json::parse(R"({"walls": [
      {"name": "tank", "shape": "tank", "min": [0, 0], "max": [4, 2], "layers": 3},
      {"shape": "box", "min": [1, 0], "max": [1.2, 0.5], "open_top": false}]})");
  const auto solids = solids_from_scene(scene, "dam.json", 2, 0.3);
  ASSERT_EQ(solids.size(), 2u);
  EXPECT_EQ(solids[0].name, "tank");
  EXPECT_EQ(solids[0].shape, SolidDef::Shape::Tank);
  EXPECT_TRUE(solids[0].open_top);
  EXPECT_TRUE(solids[0].extruded);
  EXPECT_DOUBLE_EQ(solids[0].min.z(), -0.15);
  EXPECT_DOUBLE_EQ(solids[0].max.z(), 0.15);
  EXPECT_EQ(solids[1].name, "wall1");
  EXPECT_EQ(solids[1].shape, SolidDef::Shape::Box);

  const auto bad = nlohmann::json::parse(R"({"walls": [{"shape": "cylinder", "min": [0, 0, 0], "max": [1, 1, 1]}]})");
  try {
    solids_from_scene(bad, "dam.json", 3, 0.0);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "dam.json");
    EXPECT_EQ(e.where(), "/walls/0/shape");
  }
  const auto inverted = nlohmann::json::parse(R"({"walls": [{"shape": "box", "min": [0, 1, 0], "max": [1, 0, 1]}]})");
  EXPECT_THROW(solids_from_scene(inverted, "dam.json", 3, 0.0), InputError);
}

TEST(Solids, TransformsComeFromTheManifest) {
  Manifest m;
  EXPECT_EQ(solid_transform(m, 3, "gate"), Eigen::Matrix4d::Identity());
  m.extra = nlohmann::json::parse(R"({"solid_transforms": {"3": {"gate": [1,0,0,0.5, 0,1,0,0, 0,0,1,0, 0,0,0,1]}}})");
  Eigen::Matrix4d expect = Eigen::Matrix4d::Identity();
  expect(0, 3) = 0.5;
  EXPECT_EQ(solid_transform(m, 3, "gate"), expect);
  EXPECT_EQ(solid_transform(m, 4, "gate"), Eigen::Matrix4d::Identity());
  EXPECT_EQ(solid_transform(m, 3, "tank"), Eigen::Matrix4d::Identity());
  m.extra["solid_transforms"]["5"]["gate"] = {1, 2, 3};
  EXPECT_THROW(solid_transform(m, 5, "gate"), InputError);
  m.extra["solid_transforms"]["6"]["gate"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 0, 0, 1};
  EXPECT_THROW(solid_transform(m, 6, "gate"), InputError);  // not affine
}

TEST(SurfaceSettings, DefaultsAndEveryKey) {
  const double l0 = 0.02;
  const SurfaceSettings d = SurfaceSettings::from_params(P("{}"), l0);
  EXPECT_EQ(d.method, Method::LevelSet);
  EXPECT_DOUBLE_EQ(d.voxel, 0.6);
  EXPECT_DOUBLE_EQ(d.slab_depth, 20 * l0);
  EXPECT_DOUBLE_EQ(d.solid_thickness, 2 * l0);
  EXPECT_DOUBLE_EQ(d.levelset.radius, 1.0);
  ASSERT_EQ(d.levelset.filters.size(), 1u);
  EXPECT_EQ(d.levelset.filters[0].kind, FilterOp::Kind::MeanCurvature);
  EXPECT_DOUBLE_EQ(d.levelset.filters[0].amount, 0.25);
  EXPECT_DOUBLE_EQ(d.mc.kernel_radius, 1.5);

  const SurfaceSettings s = SurfaceSettings::from_params(P(R"({"method": "mc", "voxel": 0.3, "slab_depth": 0.5,
      "solid_thickness": 0.05, "calibrate": false,
      "levelset": {"radius": 1.25, "adaptivity": 0.2, "renormalization": "weno5", "filters": [
        {"op": "dilate", "distance": 1}, {"op": "gaussian", "width": 0.5}, {"op": "laplacian", "time": 0.1},
        {"op": "erode", "distance": 1}]},
      "mc": {"kernel": "zhu_bridson2005", "kernel_radius": 2.5}})"), l0);
  EXPECT_EQ(s.method, Method::MarchingCubes);
  EXPECT_DOUBLE_EQ(s.voxel, 0.3);
  EXPECT_DOUBLE_EQ(s.slab_depth, 0.5);
  EXPECT_FALSE(s.calibrate);
  EXPECT_DOUBLE_EQ(s.levelset.radius, 1.25);
  EXPECT_EQ(s.levelset.renormalization, Renormalization::Weno5);
  ASSERT_EQ(s.levelset.filters.size(), 4u);
  EXPECT_EQ(s.levelset.filters[1].kind, FilterOp::Kind::Gaussian);
  EXPECT_DOUBLE_EQ(s.levelset.filters[2].amount, 0.1);
  EXPECT_DOUBLE_EQ(s.mc.kernel_radius, 2.5);
}

TEST(SurfaceSettings, ErrorsNameTheKey) {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {R"({"methd": "mc"})", "/methd"},
      {R"({"method": "marching"})", "/method"},
      {R"({"voxel": 0})", "/voxel"},
      {R"({"levelset": {"radius": 0.5}})", "/levelset/radius"},
      {R"({"levelset": {"filters": [{"op": "blur"}]}})", "/levelset/filters/0/op"},
      {R"({"levelset": {"filters": [{"op": "dilate"}]}})", "/levelset/filters/0/distance"},
      {R"({"levelset": {"filters": [{"op": "dilate", "distance": 1, "time": 2}]}})", "/levelset/filters/0/time"},
      {R"({"mc": {"kernel": "yu_turk2013"}})", "/mc/kernel"},
  };
  for (const auto& [text, where] : bad) {
    try {
      SurfaceSettings::from_params(P(text), 0.01);
      ADD_FAILURE() << text << " accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.where(), where) << text << ": " << e.what();
    }
  }
}
