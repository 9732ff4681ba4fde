// `mpsfx simulate` end to end: cache and manifest on success; on divergence exit 3, a diagnosis, and every
// frame written before it intact; a malformed scene exits 1 naming the file and field.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "../sim/scene_fixtures.h"
#include "cli_runner.h"
#include "sim/cache/cache.h"

namespace fs = std::filesystem;
using namespace mpsfx;

namespace {
class CliSimulate : public ::testing::Test {
protected:
  void SetUp() override {
    dir = fs::temp_directory_path() / ("mpsfx_cli_sim_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  fs::path write_scene(double dt_fixed, const std::string& extra = "") {
    nlohmann::json j = test::small_dambreak_json();
    j["name"] = "cli_small";
    j["time"]["end"] = 0.2;
    if (dt_fixed > 0) j["solver"]["dt_fixed"] = dt_fixed;
    if (!extra.empty()) j["solver"][extra] = 1;
    const fs::path f = dir / "scene.json";
    std::ofstream(f) << j.dump(2);
    return f;
  }
  fs::path dir;
};
}  // namespace

TEST_F(CliSimulate, WritesCacheAndManifest) {
  const auto scene = write_scene(0);
  const auto r = test::run_mpsfx("simulate " + scene.string() + " -o " + (dir / "out").string() + " --threads 2",
                                 dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const Manifest m = read_manifest(dir / "out");
  ASSERT_EQ(m.frames.size(), 5u);  // t = 0, 0.05, ..., 0.2
  EXPECT_NEAR(m.frames.back().time, 0.2, 1e-12);
  EXPECT_EQ(m.extra["status"], "complete");
  const ParticleFrame f = read_frame(cache_dir(dir / "out") / m.frames.back().file);
  EXPECT_EQ(f.size(), m.frames.back().total);
  EXPECT_NE(r.out.find("particle-steps/s"), std::string::npos);
}

TEST_F(CliSimulate, UntilBetweenFramesRunsOnToTheNextFrameAndSaysSo) {
  // Frames every 0.05 s: --until 0.07 ends with the frame at 0.1 (not 0.05, short of the time asked for); past the
  // scene's end (0.2 s) it stops at the last frame. Both print a note; a time on the grid prints none.
  const auto scene = write_scene(0);
  auto r = test::run_mpsfx("simulate " + scene.string() + " -o " + (dir / "a").string() + " --until 0.07 -q", dir);
  ASSERT_EQ(r.status, 0) << r.err;
  Manifest m = read_manifest(dir / "a");
  ASSERT_EQ(m.frames.size(), 3u);
  EXPECT_NEAR(m.frames.back().time, 0.1, 1e-12);
  EXPECT_NE(r.err.find("--until 0.07 s lies between frames"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("0.1 s"), std::string::npos) << r.err;

  r = test::run_mpsfx("simulate " + scene.string() + " -o " + (dir / "b").string() + " --until 0.05 -q", dir);
  ASSERT_EQ(r.status, 0) << r.err;
  m = read_manifest(dir / "b");
  ASSERT_EQ(m.frames.size(), 2u);
  EXPECT_NEAR(m.frames.back().time, 0.05, 1e-12);
  EXPECT_EQ(r.err.find("note:"), std::string::npos) << r.err;

  r = test::run_mpsfx("simulate " + scene.string() + " -o " + (dir / "c").string() + " --until 9 -q", dir);
  ASSERT_EQ(r.status, 0) << r.err;
  m = read_manifest(dir / "c");
  EXPECT_NEAR(m.frames.back().time, 0.2, 1e-12);
  EXPECT_NE(r.err.find("past the scene's end"), std::string::npos) << r.err;
}

TEST_F(CliSimulate, OneAndTwoThreadsWriteTheSameParticles) {
  // --threads changes the speed, never the result: every particle's id, position, velocity, pressure and number
  // density in the last frame agree bit for bit, and so do the .vdb files' bytes (their OpenVDB id is made from
  // their contents, make_vdb_id_from_contents).
  // The small 2D dam break, and the repository's 3D one (8000 particles, cg_aggregation) for its first frame.
  const std::vector<std::pair<fs::path, std::string>> cases = {
      {write_scene(0), "0.1"}, {fs::path(MPSFX_SOURCE_DIR) / "scenes" / "dambreak_3d.json", "0.04"}};
  for (const auto& [scene, until] : cases) {
    SCOPED_TRACE(scene.filename().string());
    const fs::path out = dir / scene.stem();
    for (const char* t : {"1", "2"}) {
      const auto r = test::run_mpsfx("simulate " + scene.string() + " -o " + (out / t).string() + " --until " +
                                         until + " -q --threads " + t,
                                     dir);
      ASSERT_EQ(r.status, 0) << r.err;
    }
    const Manifest m1 = read_manifest(out / "1"), m2 = read_manifest(out / "2");
    ASSERT_EQ(m1.frames.size(), m2.frames.size());
    EXPECT_EQ(m1.extra["steps"], m2.extra["steps"]);
    const ParticleFrame a = read_frame(cache_dir(out / "1") / m1.frames.back().file);
    const ParticleFrame b = read_frame(cache_dir(out / "2") / m2.frames.back().file);
    ASSERT_EQ(a.size(), b.size());
    ASSERT_GT(a.size(), 100u);
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.position, b.position);
    EXPECT_EQ(a.velocity, b.velocity);
    EXPECT_EQ(a.pressure, b.pressure);
    EXPECT_EQ(a.number_density, b.number_density);
    for (const auto& f : m1.frames)
      EXPECT_EQ(test::slurp(cache_dir(out / "1") / f.file), test::slurp(cache_dir(out / "2") / f.file)) << f.file;
    // And the flow has moved, so the comparison is not of the initial state.
    const ParticleFrame f0 = read_frame(cache_dir(out / "1") / m1.frames.front().file);
    EXPECT_NE(f0.position, a.position);
  }
}

TEST_F(CliSimulate, DivergenceKeepsLastGoodFrameAndExplains) {
  const auto scene = write_scene(0.02);  // 20x the Courant limit
  const auto r = test::run_mpsfx("simulate " + scene.string() + " -o " + (dir / "out").string(), dir);
  EXPECT_EQ(r.status, 3) << r.out << r.err;
  EXPECT_NE(r.err.find("diverged"), std::string::npos) << r.err;
  const Manifest m = read_manifest(dir / "out");
  EXPECT_EQ(m.extra["status"], "diverged");
  ASSERT_GE(m.frames.size(), 1u);
  for (const auto& rec : m.frames) EXPECT_NO_THROW(read_frame(cache_dir(dir / "out") / rec.file)) << rec.file;
  for (const auto& e : fs::directory_iterator(cache_dir(dir / "out")))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << "temporary left behind";
}

// Fluid that leaves the domain is removed at the start of the next step; a frame written between the two held it,
// so a run diverging with particles flying off kept a "last good frame" with particles 1e14 m away, which `surface`
// then refused (found 2026-12-25, helper-29's review). Every frame now holds only what the run goes on with.
TEST_F(CliSimulate, NoFrameHoldsFluidThatLeftTheDomain) {
  const auto scene = dir / "runaway.json";
  std::ofstream(scene) << R"({"name": "runaway", "dimension": 2, "l0": 0.02,
    "domain": {"min": [-0.1, -0.1], "max": [0.5, 0.6]}, "time": {"end": 1, "fps": 50},
    "materials": {"water": {"density": 1000, "viscosity": 0.001}},
    "fluid": [{"material": "water", "box": {"min": [0, 0], "max": [0.1, 0.2]}}],
    "walls": [{"name": "tank", "shape": "tank", "min": [0, 0], "max": [0.4, 0.5]}],
    "solver": {"courant": 0.2, "max_velocity": 1e300, "dt_fixed": 0.02, "max_iterations": 50}})";
  const auto r = test::run_mpsfx("simulate " + scene.string() + " -o " + (dir / "out").string() + " -q", dir);
  ASSERT_EQ(r.status, 3) << r.out << r.err;
  EXPECT_NE(r.err.find("fluid particles left the domain in one step"), std::string::npos) << r.err;
  const Manifest m = read_manifest(dir / "out");
  ASSERT_GE(m.frames.size(), 10u);  // measured 47
  std::size_t outside = 0;
  for (const auto& rec : m.frames) {
    const ParticleFrame f = read_frame(cache_dir(dir / "out") / rec.file);
    EXPECT_EQ(f.size(), rec.total) << rec.file;
    for (std::size_t i = 0; i < f.size(); ++i)
      outside += !(f.position[i].x() >= -0.1f && f.position[i].x() <= 0.5f && f.position[i].y() >= -0.1f &&
                   f.position[i].y() <= 0.6f);
  }
  EXPECT_EQ(outside, 0u);  // before: 2 in the last frame
  EXPECT_LT(m.frames.back().total, m.frames.front().total);  // some left, and are in no frame after
}

TEST_F(CliSimulate, BadSceneNamesFileAndField) {
  const auto scene = write_scene(0, "courant_number");
  const auto r = test::run_mpsfx("simulate " + scene.string() + " -o " + (dir / "out").string(), dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("scene.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("/solver/courant_number"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out" / "cache" / "manifest.json"));
}
