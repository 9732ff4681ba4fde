// Golden images: small fixed scenes through both renderers, compared with tests/golden/*.png by the same
// compare_images() that `mpsfx imgdiff` uses, each with its own FLIP threshold. Deliberate changes (the camera
// turned by 1 degree, a material colour shifted) must fail the same comparison, so the thresholds are proven to
// catch regressions and not only to pass identical images.
//
// Refreshing the goldens is deliberate, never automatic: scripts/update_goldens.sh (MPSFX_UPDATE_GOLDEN=1) writes
// the current renders over tests/golden/ and reports each case as skipped; review the diff before committing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include <fmt/format.h>
#include <Eigen/Geometry>

#include "fixtures.h"
#include "render/imgdiff.h"
#include "render/render_job.h"

using namespace mpsfx;
using namespace mpsfx::render;
using namespace mpsfx::render::test;

namespace {

const std::filesystem::path kGoldenDir = std::filesystem::path(MPSFX_SOURCE_DIR) / "tests" / "golden";

bool updating() {
  const char* v = std::getenv("MPSFX_UPDATE_GOLDEN");
  return v && std::string(v) == "1";
}

struct Case {
  std::string name;      // tests/golden/<name>.png
  std::string renderer;  // embree or gl
  double threshold;      // mean FLIP
};

// The analytic scenes. "spheres": water, blood, glossy tissue, a rough metal tool, inside a glass tank on the
// floor. "nested": an air bubble inside a water drop, next to a translucent (rough) viscoelastic blob.
void write_scene(const std::string& scene, const std::filesystem::path& dir) {
  const auto m = dir / "mesh";
  std::filesystem::create_directories(m);
  if (scene == "spheres") {
    write_ply(m / "water_0000.ply", make_sphere({-0.22f, 0.12f, 0.0f}, 0.12f, 32, 64));
    write_ply(m / "blood_0000.ply", make_sphere({0.02f, 0.08f, 0.08f}, 0.08f, 24, 48));
    write_ply(m / "tissue_0000.ply", make_box({0.12f, 0.0f, -0.12f}, {0.3f, 0.18f, 0.02f}));
    write_ply(m / "solid_tool_0000.ply", make_sphere({0.25f, 0.25f, -0.05f}, 0.06f, 24, 48));
    write_ply(m / "solid_tank_0000.ply", make_tank({-0.45f, 0.0f, -0.25f}, {0.45f, 0.35f, 0.25f}, 0.01f));
  } else {
    write_ply(m / "water_0000.ply", make_sphere({-0.15f, 0.15f, 0.0f}, 0.15f, 48, 96));
    write_ply(m / "air_0000.ply", make_sphere({-0.12f, 0.17f, 0.05f}, 0.06f, 24, 48));
    write_ply(m / "goo_0000.ply", make_sphere({0.17f, 0.1f, 0.0f}, 0.1f, 32, 64));
  }
}

nlohmann::json scene_json(const std::string& scene) {
  if (scene == "spheres")
    return nlohmann::json::parse(R"({"render": {"spp": 16, "max_depth": 8, "seed": 7,
        "camera": {"position": [0, 0.45, 1.25], "target": [0, 0.12, 0], "fov": 40, "size": [160, 120]}}})");
  return nlohmann::json::parse(R"({"render": {"spp": 16, "max_depth": 10, "seed": 7,
      "camera": {"position": [0.05, 0.35, 0.9], "target": [0.0, 0.12, 0], "fov": 40, "size": [160, 120]},
      "materials": {"goo": {"preset": "viscoelastic"}}}})");
}

std::vector<SceneInfo::Named> scene_materials(const std::string& scene) {
  if (scene == "spheres") return {{"water", "fluid"}, {"blood", "fluid"}, {"tissue", "elastic"}};
  return {{"water", "fluid"}, {"air", "fluid"}, {"goo", "viscoelastic"}};
}

// Renders `scene` (with `tweak` applied to its JSON) through `renderer` into a temporary directory and returns
// the frame's path inside `dir`.
std::filesystem::path render_case(const std::string& scene, const std::string& renderer, const TempDir& dir,
                                  const std::function<void(nlohmann::json&)>& tweak = {}) {
  write_scene(scene, dir.path());
  RenderRequest r;
  r.dir = dir.path();
  r.scene = scene_json(scene);
  if (tweak) tweak(r.scene);
  r.scene_label = scene + ".json";
  r.materials = scene_materials(scene);
  r.frames = {0};
  r.renderer = renderer;
  r.progress = false;
  render_sequence(r);
  return frame_png(dir.path(), 0);
}

DiffResult against_golden(const Case& c, const std::filesystem::path& png) {
  const DiffResult d = compare_files(kGoldenDir / (c.name + ".png"), png, Metric::Flip, c.threshold);
  ::testing::Test::RecordProperty("flip_" + c.name, fmt::format("{:.5f}", d.value));
  return d;
}

// The camera turned about its up axis by `deg` degrees (the target swings around the camera).
void yaw_camera(nlohmann::json& j, double deg) {
  auto& cam = j["render"]["camera"];
  const Eigen::Vector3d pos(cam["position"][0], cam["position"][1], cam["position"][2]);
  const Eigen::Vector3d tgt(cam["target"][0], cam["target"][1], cam["target"][2]);
  const Eigen::Vector3d t = Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d::UnitY()) * (tgt - pos) + pos;
  cam["target"] = {t.x(), t.y(), t.z()};
}

const std::vector<Case>& cases() {
  // Thresholds, against values measured when the goldens were made (docs/render.md): Embree's SSE4.2 kernels move
  // these images by 4e-5 from AVX-512 ones; llvmpipe at 128- or 256-bit vectors and 1 or 2 threads by 0 (softpipe,
  // a different rasteriser, by 0.016). The perturbations below move them by 0.015-0.13.
  static const std::vector<Case> all = {
      {"spheres_embree", "embree", 0.005}, {"spheres_gl", "gl", 0.005}, {"nested_embree", "embree", 0.005}};
  return all;
}

std::string scene_of(const Case& c) { return c.name.substr(0, c.name.find('_')); }

}  // namespace

class Golden : public ::testing::TestWithParam<Case> {};

TEST_P(Golden, MatchesTheStoredImage) {
  const Case& c = GetParam();
  TempDir dir("golden_" + c.name);
  const auto png = render_case(scene_of(c), c.renderer, dir);
  if (updating()) {
    std::filesystem::copy_file(png, kGoldenDir / (c.name + ".png"), std::filesystem::copy_options::overwrite_existing);
    GTEST_SKIP() << "golden " << c.name << " refreshed";
  }
  const DiffResult d = against_golden(c, png);
  EXPECT_TRUE(d.pass) << c.name << ": mean FLIP " << d.value << " > " << c.threshold;
}

TEST_P(Golden, CameraTurnedByOneDegreeFails) {
  if (updating()) GTEST_SKIP();
  const Case& c = GetParam();
  TempDir dir("golden_yaw_" + c.name);
  const auto png = render_case(scene_of(c), c.renderer, dir, [](nlohmann::json& j) { yaw_camera(j, 1.0); });
  const DiffResult d = against_golden(c, png);
  EXPECT_FALSE(d.pass) << c.name << ": a 1 degree turn passed with FLIP " << d.value;
  EXPECT_GT(d.value, 1.5 * c.threshold);  // with a margin, not by a hair
}

TEST_P(Golden, ShiftedMaterialColourFails) {
  if (updating()) GTEST_SKIP();
  const Case& c = GetParam();
  TempDir dir("golden_colour_" + c.name);
  const auto png = render_case(scene_of(c), c.renderer, dir, [&](nlohmann::json& j) {
    // spheres: the tissue from pink to orange; nested: the gel's absorption from amber to blue-green.
    if (scene_of(c) == "spheres")
      j["render"]["materials"]["tissue"] = {{"color", {0.80, 0.50, 0.30}}};
    else
      j["render"]["materials"]["goo"]["absorption"] = {12.0, 4.0, 2.0};
  });
  const DiffResult d = against_golden(c, png);
  EXPECT_FALSE(d.pass) << c.name << ": a colour shift passed with FLIP " << d.value;
  EXPECT_GT(d.value, 1.5 * c.threshold);
}

INSTANTIATE_TEST_SUITE_P(Scenes, Golden, ::testing::ValuesIn(cases()),
                         [](const ::testing::TestParamInfo<Case>& i) { return i.param.name; });

TEST(GoldenPortability, EmbreeIsaDoesNotMoveTheImageBeyondTheThreshold) {
  // CI machines may lack AVX-512: Embree's SSE4.2 kernels intersect with different rounding, so some paths take
  // other turns. The golden threshold must absorb that.
  if (updating()) GTEST_SKIP();
  for (const Case& c : cases()) {
    if (c.renderer != "embree") continue;
    TempDir dir("golden_isa_" + c.name);
    write_scene(scene_of(c), dir.path());
    RenderRequest r;
    r.dir = dir.path();
    r.scene = scene_json(scene_of(c));
    r.scene_label = "isa.json";
    r.materials = scene_materials(scene_of(c));
    r.frames = {0};
    r.progress = false;
    r.embree_isa = "sse4.2";
    render_sequence(r);
    const DiffResult d = against_golden(c, frame_png(dir.path(), 0));
    EXPECT_LT(d.value, 0.1 * c.threshold) << c.name << " with Embree sse4.2";
  }
}
