// The render block: defaults, presets by name and kind, overrides, and errors that name the JSON path.
#include <gtest/gtest.h>

#include "fixtures.h"
#include "render/render_config.h"
#include "sim/util/error.h"

using namespace mpsfx;
using namespace mpsfx::render;
using mpsfx::render::test::config;

namespace {
std::string error_where(const std::string& json, std::vector<SceneInfo::Named> mats = {{"water", "fluid"}}) {
  try {
    config(json, mats);
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "test.json");
    return e.where() + " | " + e.reason();
  }
  ADD_FAILURE() << "accepted: " << json;
  return {};
}
}  // namespace

TEST(RenderConfig, DefaultsGiveEveryMaterialAPresetBySceneNameOrKind) {
  const RenderConfig c = config("{}", {{"water", "fluid"}, {"blood", "fluid"}, {"goo", "viscoelastic"},
                                       {"vessel", "elastic"}, {"bubbles", "fluid"}, {"slurry", "fluid"},
                                       {"tank", "wall"}, {"wall1", "wall"}},
                                {"scalpel_tool"});
  auto preset = [&](const std::string& n) { return c.materials[c.material_of(n)].preset; };
  EXPECT_EQ(preset("water"), "water");
  EXPECT_EQ(preset("blood"), "blood");
  EXPECT_EQ(preset("goo"), "viscoelastic");
  EXPECT_EQ(preset("vessel"), "tissue");
  EXPECT_EQ(preset("bubbles"), "air");
  EXPECT_EQ(preset("slurry"), "water");  // by kind
  EXPECT_EQ(preset("tank"), "glass");
  EXPECT_EQ(preset("wall1"), "wall");
  EXPECT_EQ(preset("scalpel_tool"), "metal");
  // Physical defaults: water IOR, blood deep red (red absorbed least), air above liquids in priority.
  const Material& w = c.materials[c.material_of("water")];
  EXPECT_FLOAT_EQ(w.ior, 1.333f);
  const Material& b = c.materials[c.material_of("blood")];
  EXPECT_LT(b.absorption[0] * 10, b.absorption[1]);
  EXPECT_GT(c.materials[c.material_of("bubbles")].priority, w.priority);
  EXPECT_EQ(c.materials[c.material_of("vessel")].type, MaterialType::Plastic);
  EXPECT_EQ(c.materials[c.material_of("scalpel_tool")].type, MaterialType::Conductor);
  EXPECT_TRUE(c.floor.enabled);
  EXPECT_EQ(c.materials[c.floor.material].preset, "floor");
  EXPECT_TRUE(c.sky.enabled);
  EXPECT_EQ(c.lights.size(), 1u);
  EXPECT_EQ(c.renderer, "embree");
  EXPECT_EQ(c.camera.width, 1280);
  EXPECT_EQ(c.camera.height, 720);
}

TEST(RenderConfig, ExplicitSettingsAreRead) {
  const RenderConfig c = config(R"({
    "renderer": "gl", "spp": 8, "max_depth": 5, "exposure": 1.5, "caustics": true,
    "camera": {"position": [0, 1, 3], "target": [0, 0.5, 0], "fov": 30, "size": [320, 200]},
    "lights": [{"type": "area", "position": [0, 2, 0], "target": [0, 0, 0], "size": [0.5, 0.25],
                "radiance": [10, 9, 8]},
               {"type": "sky", "zenith": [0, 0, 1], "horizon": [1, 1, 1], "ground": [0, 0, 0], "intensity": 2}],
    "floor": {"height": -0.1, "material": {"preset": "diffuse", "color": [0.2, 0.3, 0.4]}},
    "materials": {"water": {"ior": 1.34, "absorption": [1, 0.5, 0.1], "roughness": 0.1}}
  })", {{"water", "fluid"}});
  EXPECT_EQ(c.renderer, "gl");
  EXPECT_EQ(c.spp, 8);
  EXPECT_TRUE(c.caustics);
  EXPECT_EQ(c.camera.width, 320);
  EXPECT_FLOAT_EQ(c.camera.fov_y_deg, 30.0f);
  ASSERT_EQ(c.lights.size(), 1u);
  EXPECT_NEAR(c.lights[0].normal.y(), -1.0f, 1e-6f);
  EXPECT_FLOAT_EQ(c.lights[0].area(), 0.125f);
  // The light's corners run counter-clockwise seen from below (its lit side).
  const Eigen::Vector3f n = (c.lights[0].corner(1) - c.lights[0].corner(0)).cross(c.lights[0].corner(2) - c.lights[0].corner(0));
  EXPECT_GT(n.dot(c.lights[0].normal), 0.0f);
  EXPECT_TRUE(c.sky.enabled);
  EXPECT_FLOAT_EQ(c.sky.zenith[2], 2.0f);
  EXPECT_FALSE(c.floor.auto_height);
  EXPECT_FLOAT_EQ(c.floor.height, -0.1f);
  EXPECT_FLOAT_EQ(c.materials[c.floor.material].color[2], 0.4f);
  const Material& w = c.materials[c.material_of("water")];
  EXPECT_FLOAT_EQ(w.ior, 1.34f);
  EXPECT_FLOAT_EQ(w.roughness, 0.1f);
  EXPECT_FLOAT_EQ(w.absorption[0], 1.0f);
}

TEST(RenderConfig, ChangingTheTypeStartsFromThatTypesDefaults) {
  const RenderConfig c = config(R"({"materials": {"water": {"type": "conductor", "roughness": 0.2}}})",
                                {{"water", "fluid"}});
  const Material& m = c.materials[c.material_of("water")];
  EXPECT_EQ(m.type, MaterialType::Conductor);
  EXPECT_FLOAT_EQ(m.roughness, 0.2f);
  EXPECT_GT(m.k[0], 1.0f);
}

TEST(RenderConfig, ErrorsNameTheJsonPath) {
  EXPECT_EQ(error_where(R"({"spp": 0})").substr(0, 4), "/spp");
  EXPECT_NE(error_where(R"({"sp": 4})").find("/sp | unknown key"), std::string::npos);
  EXPECT_NE(error_where(R"({"camera": {"size": [0, 10]}})").find("/camera/size/0"), std::string::npos);
  EXPECT_NE(error_where(R"({"camera": {"size": [100000, 10]}})").find("/camera/size/0"), std::string::npos);
  EXPECT_NE(error_where(R"({"camera": {"size": [10.5, 10]}})").find("/camera/size/0"), std::string::npos);
  EXPECT_NE(error_where(R"({"camera": {"size": [16384, 16384]}})").find("out of range"), std::string::npos);
  EXPECT_NE(error_where(R"({"camera": {"position": [0, 0, 0], "target": [0, 0, 0]}})").find("/camera/target"),
            std::string::npos);
  EXPECT_NE(error_where(R"({"camera": {"position": [0, 5, 0], "target": [0, 0, 0]}})").find("/camera/up"),
            std::string::npos);
  EXPECT_NE(error_where(R"({"camera": {"fov": 180}})").find("/camera/fov"), std::string::npos);
  EXPECT_NE(error_where(R"({"lights": [{"type": "spot"}]})").find("/lights/0/type"), std::string::npos);
  EXPECT_NE(error_where(R"({"lights": [{"type": "sky"}, {"type": "sky"}]})").find("only one sky"), std::string::npos);
  EXPECT_NE(error_where(R"({"materials": {"watr": {}}})").find("/materials/watr | no scene material"),
            std::string::npos);
  EXPECT_NE(error_where(R"({"materials": {"water": {"ior": 0.5}}})").find("/materials/water/ior"), std::string::npos);
  // A key of another material type is as unknown as a misspelt one.
  EXPECT_NE(error_where(R"({"materials": {"water": {"eta": [1, 1, 1]}}})").find("/materials/water/eta | unknown"),
            std::string::npos);
  EXPECT_NE(error_where(R"({"materials": {"water": {"preset": "lava"}}})").find("/materials/water/preset"),
            std::string::npos);
  EXPECT_NE(error_where(R"({"floor": {"material": {"preset": "water"}}})").find("/floor/material"), std::string::npos);
  EXPECT_NE(error_where(R"({"renderer": "cycles"})").find("/renderer"), std::string::npos);
}

TEST(RenderConfig, CommandLineChecks) {
  EXPECT_THROW(check_image_size(0, 10, "--size"), InputError);
  EXPECT_THROW(check_image_size(20000, 10, "--size"), InputError);
  EXPECT_NO_THROW(check_image_size(1280, 720, "--size"));
  EXPECT_THROW(check_spp(0, "--spp"), InputError);
}

TEST(RenderConfig, DefaultCameraFramesTheDomain) {
  SceneInfo info;
  info.materials = {{"water", "fluid"}};
  read_scene_extent(nlohmann::json::parse(R"({"dimension": 3, "domain": {"min": [0, 0, 0], "max": [2, 1, 1]}})"), info);
  ASSERT_TRUE(info.domain);
  const RenderConfig c = parse_render_config(Params::from_json(nlohmann::json::object(), "s.json"), info);
  EXPECT_NEAR((c.camera.target - Eigen::Vector3f(1, 0.5f, 0.5f)).norm(), 0.0f, 1e-6f);
  // Every domain corner projects inside the image.
  for (int i = 0; i < 8; ++i) {
    Eigen::Vector2f px;
    ASSERT_TRUE(c.camera.project(info.domain->corner(static_cast<Eigen::AlignedBox3f::CornerType>(i)), px));
    EXPECT_GE(px.x(), 0.0f);
    EXPECT_LE(px.x(), c.camera.width);
    EXPECT_GE(px.y(), 0.0f);
    EXPECT_LE(px.y(), c.camera.height);
  }
}
