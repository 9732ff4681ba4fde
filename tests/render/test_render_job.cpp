// `mpsfx render` as a library call: frames and EXRs written atomically, overrides checked, a failing frame named.
#include <gtest/gtest.h>

#include <fstream>

#include <fmt/format.h>
#include <OpenImageIO/imageio.h>

#include "fixtures.h"
#include "render/render_job.h"
#include "sim/util/error.h"

using namespace mpsfx;
using namespace mpsfx::render;
using namespace mpsfx::render::test;

namespace {

RenderRequest request(const std::filesystem::path& dir, std::vector<int> frames) {
  RenderRequest r;
  r.dir = dir;
  r.scene = nlohmann::json::parse(R"({"name": "job", "dimension": 3,
      "domain": {"min": [-0.5, 0, -0.5], "max": [0.5, 1, 0.5]},
      "render": {"spp": 2, "camera": {"size": [32, 24]}}})");
  r.scene_label = "job.json";
  r.materials = {{"water", "fluid"}};
  r.frames = std::move(frames);
  r.progress = false;
  return r;
}

void write_meshes(const std::filesystem::path& dir, std::initializer_list<int> frames) {
  std::filesystem::create_directories(dir / "mesh");
  for (int f : frames)
    write_ply(dir / "mesh" / fmt::format("water_{:04d}.ply", f), make_sphere({0, 0.2f + 0.05f * f, 0}, 0.2f, 12, 24));
  write_ply(dir / "mesh" / "solid_tank_0000.ply", make_tank({-0.45f, 0, -0.45f}, {0.45f, 0.5f, 0.45f}, 0.02f));
}

bool no_temporaries(const std::filesystem::path& dir) {
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().filename().string().front() == '.') return false;
  return true;
}

}  // namespace

TEST(RenderJob, WritesEveryFrameAsPngAndExr) {
  TempDir d("job");
  write_meshes(d.path(), {0, 1});
  RenderRequest r = request(d.path(), {0, 1});
  r.exr = true;
  const RenderSummary s = render_sequence(r);
  EXPECT_EQ(s.frames, 2);
  EXPECT_EQ(s.renderer, "embree");
  EXPECT_EQ(s.rays.camera_rays, 2u * 32 * 24 * 2);
  for (int f : {0, 1}) {
    const DisplayImage png = read_display_image(frame_png(d.path(), f));
    EXPECT_EQ(png.width, 32);
    EXPECT_EQ(png.height, 24);
    auto in = OIIO::ImageInput::open((frames_dir(d.path()) / fmt::format("frame_{:04d}.exr", f)).string());
    ASSERT_TRUE(in);
    EXPECT_EQ(in->spec().format, OIIO::TypeDesc::HALF);
  }
  EXPECT_TRUE(no_temporaries(frames_dir(d.path())));
}

TEST(RenderJob, OverridesReplaceTheRenderBlock) {
  TempDir d("job_override");
  write_meshes(d.path(), {0});
  RenderRequest r = request(d.path(), {0});
  r.renderer = "gl";
  r.size = std::make_pair(20, 10);
  EXPECT_EQ(render_sequence(r).renderer, "gl");
  EXPECT_EQ(read_display_image(frame_png(d.path(), 0)).width, 20);
  r.size = std::make_pair(0, 10);
  EXPECT_THROW(render_sequence(r), InputError);
  r.size.reset();
  r.spp = 0;
  EXPECT_THROW(render_sequence(r), InputError);
  r.spp.reset();
  r.renderer = "raytracer";
  EXPECT_THROW(render_sequence(r), InputError);
}

// A frame without meshes is found before any frame is rendered (until 2026-12-25 frame 0 was written first and the
// job stopped at frame 1, after minutes of path tracing at production sizes).
TEST(RenderJob, MissingFrameIsNamedBeforeAnyFrameIsRendered) {
  TempDir d("job_missing");
  write_meshes(d.path(), {0, 2});
  try {
    render_sequence(request(d.path(), {0, 1, 2}));
    FAIL() << "frame 1 has no water mesh";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), "frame 1");
    EXPECT_NE(std::string(e.what()).find("no mesh files for this frame"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(frames_dir(d.path())));  // nothing made
}

TEST(RenderJob, UnwritableOutputIsAnErrorBeforeAnyFrame) {
  TempDir d("job_unwritable");
  write_meshes(d.path(), {0});
  { std::ofstream(d.path() / "frames") << "a file where the frames directory should be"; }
  EXPECT_THROW(render_sequence(request(d.path(), {0})), InputError);
  EXPECT_TRUE(std::filesystem::is_regular_file(d.path() / "frames"));
}

TEST(RenderJob, RenderBlockErrorsNameTheSceneFile) {
  TempDir d("job_badblock");
  write_meshes(d.path(), {0});
  RenderRequest r = request(d.path(), {0});
  r.scene["render"]["camera"]["fov"] = 0;
  try {
    render_sequence(r);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "job.json");
    EXPECT_EQ(e.where(), "/render/camera/fov");
  }
}
