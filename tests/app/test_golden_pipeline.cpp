// The pipeline golden: a stored particle cache (tests/data/tiny_cache: a 2D dam break of 128 particles, written by
// `mpsfx simulate`) goes through the whole surface -> render path of the command line (`mpsfx surface`, level-set
// method, then `mpsfx render` with each renderer), and `mpsfx imgdiff` compares the frame with
// tests/golden/pipeline_<renderer>.png under a per-case FLIP threshold. A camera turned by 1 degree and a surface
// 10% coarser must fail the same comparison by a margin, so the threshold is shown to catch regressions of the
// path, not only to pass identical images.
//
// Refreshing is deliberate, never automatic: scripts/update_goldens.sh runs MatchesTheStoredImage with
// MPSFX_UPDATE_GOLDEN=1, which copies the renders over the goldens and reports each case as skipped.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>

#include <fmt/format.h>

#include "cli_runner.h"
#include "sim/cache/cache.h"

namespace fs = std::filesystem;
using mpsfx::test::run_mpsfx;

namespace {

const fs::path kSource = MPSFX_SOURCE_DIR;
const fs::path kGoldenDir = kSource / "tests" / "golden";
const fs::path kCache = kSource / "tests" / "data" / "tiny_cache" / "cache";

bool updating() {
  const char* v = std::getenv("MPSFX_UPDATE_GOLDEN");
  return v && std::string(v) == "1";
}

struct Case {
  std::string renderer;
  double threshold;  // mean FLIP
  std::string name() const { return "pipeline_" + renderer; }
};

// Each test's own temporary directory.
struct Scratch : mpsfx::test::ScratchDir {
  Scratch() : ScratchDir("mpsfx_golden_pipeline_") {}
};

// A copy of the stored cache in dir/cache, surfaced into dir/mesh by `mpsfx surface` (the defaults: level set,
// voxel 0.6 l0, a 20 l0 slab; the stored scene has no "surface" block).
void surface_stored_cache(const fs::path& dir, const std::string& extra = "") {
  fs::copy(kCache, dir / "cache", fs::copy_options::recursive);
  const auto r = run_mpsfx("surface " + dir.string() + " --frames 1 --threads 2 " + extra, dir);
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_TRUE(fs::exists(dir / "mesh" / "water_0001.ply"));
  ASSERT_TRUE(fs::exists(dir / "mesh" / "solid_tank_0001.ply"));
}

fs::path render_frame(const fs::path& dir, const std::string& renderer, const std::string& extra = "") {
  const auto r = run_mpsfx("render " + dir.string() + " --frames 1 --threads 2 --renderer " + renderer + " " + extra,
                           dir);
  EXPECT_EQ(r.status, 0) << r.err;
  return dir / "frames" / "frame_0001.png";
}

struct Diff {
  int status = -1;
  double flip = -1.0;
};

// `mpsfx imgdiff GOLDEN PNG --metric flip --threshold T`: exit 0 within, 1 beyond; prints "flip VALUE (...)".
Diff imgdiff(const Case& c, const fs::path& png, const fs::path& scratch) {
  const auto r = run_mpsfx(fmt::format("imgdiff {} {} --metric flip --threshold {}",
                                       (kGoldenDir / (c.name() + ".png")).string(), png.string(), c.threshold),
                           scratch);
  Diff d;
  d.status = r.status;
  if (r.out.rfind("flip ", 0) == 0) d.flip = std::atof(r.out.c_str() + 5);
  EXPECT_GE(d.flip, 0.0) << r.out << r.err;
  ::testing::Test::RecordProperty("flip_" + c.name(), fmt::format("{:.5f}", d.flip));
  return d;
}

// The camera of the manifest's render block turned about the vertical axis through its position.
void yaw_camera(const fs::path& dir, double deg) {
  mpsfx::Manifest m = mpsfx::read_manifest(dir);
  auto& cam = m.scene["render"]["camera"];
  const double px = cam["position"][0], pz = cam["position"][2];
  const double dx = double(cam["target"][0]) - px, dz = double(cam["target"][2]) - pz;
  const double a = deg * M_PI / 180.0;
  cam["target"][0] = px + std::cos(a) * dx + std::sin(a) * dz;
  cam["target"][2] = pz - std::sin(a) * dx + std::cos(a) * dz;
  mpsfx::write_manifest(dir, m);
}

// Thresholds against values measured when the goldens were made (docs/render.md): a second run gives 0 (the
// surface at 1 or 2 threads writes the same bytes, both renderers are deterministic); Embree's SSE4.2 kernels move
// the path-traced image by 1.8e-4. Deliberate changes: the 1 degree turn moves the images by 0.13 (embree) and
// 0.092 (gl), a voxel 10% coarser (0.66 l0) by 0.040 and 0.010. The preview sees a surface change far less than the path
// tracer (no refraction of the floor through the water), hence its tighter threshold; llvmpipe is exact from run
// to run, at any thread count and vector width.
const std::vector<Case>& cases() {
  static const std::vector<Case> all = {{"embree", 0.005}, {"gl", 0.002}};
  return all;
}

}  // namespace

class PipelineGolden : public ::testing::TestWithParam<Case> {};

TEST_P(PipelineGolden, MatchesTheStoredImage) {
  const Case& c = GetParam();
  Scratch s;
  surface_stored_cache(s.path());
  const fs::path png = render_frame(s.path(), c.renderer);
  if (updating()) {
    fs::copy_file(png, kGoldenDir / (c.name() + ".png"), fs::copy_options::overwrite_existing);
    GTEST_SKIP() << "golden " << c.name() << " refreshed";
  }
  const Diff d = imgdiff(c, png, s.path());
  EXPECT_EQ(d.status, 0) << c.name() << ": mean FLIP " << d.flip << " > " << c.threshold;
}

TEST_P(PipelineGolden, CameraTurnedByOneDegreeFails) {
  if (updating()) GTEST_SKIP();
  const Case& c = GetParam();
  Scratch s;
  surface_stored_cache(s.path());
  yaw_camera(s.path(), 1.0);
  const Diff d = imgdiff(c, render_frame(s.path(), c.renderer), s.path());
  EXPECT_EQ(d.status, 1) << c.name() << ": a 1 degree turn passed with FLIP " << d.flip;
  EXPECT_GT(d.flip, 1.5 * c.threshold);  // with a margin, not by a hair
}

TEST_P(PipelineGolden, SurfaceTenPercentCoarserFails) {
  // The golden guards the surface stage too: a level set at 0.66 instead of the default 0.6 l0 must not pass.
  if (updating()) GTEST_SKIP();
  const Case& c = GetParam();
  Scratch s;
  surface_stored_cache(s.path(), "--voxel 0.66");
  const Diff d = imgdiff(c, render_frame(s.path(), c.renderer), s.path());
  EXPECT_EQ(d.status, 1) << c.name() << ": a coarser surface passed with FLIP " << d.flip;
  EXPECT_GT(d.flip, 1.5 * c.threshold);
}

INSTANTIATE_TEST_SUITE_P(StoredCache, PipelineGolden, ::testing::ValuesIn(cases()),
                         [](const ::testing::TestParamInfo<Case>& i) { return i.param.renderer; });

TEST(PipelineGoldenPortability, EmbreeIsaDoesNotMoveTheImageBeyondTheThreshold) {
  // CI machines may lack AVX-512; Embree's SSE4.2 kernels round intersections differently.
  if (updating()) GTEST_SKIP();
  const Case c = cases().front();
  Scratch s;
  surface_stored_cache(s.path());
  const Diff d = imgdiff(c, render_frame(s.path(), c.renderer, "--embree-isa sse4.2"), s.path());
  EXPECT_EQ(d.status, 0);
  EXPECT_LT(d.flip, 0.1 * c.threshold) << "with Embree sse4.2";
}
