// Bubble goldens (issue 5): scenes/bubble.json simulated to 0.2 s by `mpsfx simulate`, surfaced by `mpsfx
// surface` and path-traced by `mpsfx render` at 120x160, 16 spp; `mpsfx imgdiff` compares a mid-rise frame
// (t = 0.12 s) and the frame just after the burst (t = 0.20 s; the burst is at 0.197 s since session 15) with
// tests/golden/bubble_{rise,burst}.png. So a change in the simulation, the surfacing or the rendering that alters
// the picture fails here. The same frame of bubble_no_tension.json (different physics, same camera) must fail the
// burst comparison by a margin, which shows the threshold catches a change of the physics.
//
// The simulation is bit-identical at 1 and 2 threads (positions compared through `mpsfx export`), the surface and
// the path tracer are deterministic, so the same build gives FLIP 0. The threshold, 0.01, is twice the pipeline
// golden's: Embree's kernels on other CPUs move the analytic goldens by ~2e-4, but this scene's coincident
// water-cavity and air surfaces make it sensitive to which surface of a tie a kernel reports (frame 12 at these
// settings moved by 0.005 between Embree's SSE4.2 and AVX2 kernels, measured 2026-12-17; docs/render.md). The
// no-tension frame at 0.20 s differs by 0.083 (measured 2026-12-23, session 15, with the scenes' rows closed but
// for 10 % at the water/air interface: its pieces are still in the water, while the tensioned bubble has reached the
// surface as one cap and burst; 0.081 with the rows fully closed, 0.073 and 0.055 before), 8 times the threshold.
// Refresh deliberately with scripts/update_goldens.sh (MPSFX_UPDATE_GOLDEN=1).
#include <gtest/gtest.h>

#include <cstdlib>

#include <fmt/format.h>

#include "cli_runner.h"

namespace fs = std::filesystem;
using mpsfx::test::run_mpsfx;

namespace {

const fs::path kSource = MPSFX_SOURCE_DIR;
const fs::path kGoldenDir = kSource / "tests" / "golden";
constexpr double kThreshold = 0.01;

bool updating() {
  const char* v = std::getenv("MPSFX_UPDATE_GOLDEN");
  return v && std::string(v) == "1";
}

struct Scratch : mpsfx::test::ScratchDir {
  Scratch() : ScratchDir("mpsfx_golden_bubble_") {}
};

// Simulates `scene` to 0.2 s in dir and renders frames 12 and 20; returns their paths.
std::vector<fs::path> render_bubble(const fs::path& dir, const std::string& scene) {
  auto r = run_mpsfx(fmt::format("simulate {} -o {} --until 0.2 --threads 2 -q", (kSource / scene).string(),
                                 dir.string()),
                     dir);
  EXPECT_EQ(r.status, 0) << r.err;
  // The per-frame measurements and their chart land beside the cache (gnuplot is installed by scripts/setup.sh).
  EXPECT_TRUE(fs::exists(dir / "bubble_metrics.csv"));
  EXPECT_TRUE(fs::exists(dir / "bubble_metrics.png"));
  std::vector<fs::path> out;
  for (int f : {12, 20}) {
    r = run_mpsfx(fmt::format("surface {} --frames {} --threads 2", dir.string(), f), dir);
    EXPECT_EQ(r.status, 0) << r.err;
    r = run_mpsfx(fmt::format("render {} --frames {} --size 120x160 --spp 16 --threads 2", dir.string(), f), dir);
    EXPECT_EQ(r.status, 0) << r.err;
    out.push_back(dir / "frames" / fmt::format("frame_{:04d}.png", f));
  }
  return out;
}

struct Diff {
  int status = -1;
  double flip = -1.0;
};

Diff imgdiff(const std::string& golden, const fs::path& png, const fs::path& scratch) {
  const auto r = run_mpsfx(fmt::format("imgdiff {} {} --metric flip --threshold {}",
                                       (kGoldenDir / (golden + ".png")).string(), png.string(), kThreshold),
                           scratch);
  Diff d;
  d.status = r.status;
  if (r.out.rfind("flip ", 0) == 0) d.flip = std::atof(r.out.c_str() + 5);
  EXPECT_GE(d.flip, 0.0) << r.out << r.err;
  ::testing::Test::RecordProperty("flip_" + golden, fmt::format("{:.5f}", d.flip));
  return d;
}

}  // namespace

TEST(BubbleGolden, RiseAndBurstMatchTheStoredImages) {
  Scratch s;
  const auto png = render_bubble(s.path(), "scenes/bubble.json");
  const std::vector<std::string> names = {"bubble_rise", "bubble_burst"};
  for (std::size_t k = 0; k < names.size(); ++k) {
    ASSERT_TRUE(fs::exists(png[k])) << png[k];
    if (updating()) {
      fs::copy_file(png[k], kGoldenDir / (names[k] + ".png"), fs::copy_options::overwrite_existing);
      continue;
    }
    const Diff d = imgdiff(names[k], png[k], s.path());
    EXPECT_EQ(d.status, 0) << names[k] << ": mean FLIP " << d.flip << " > " << kThreshold;
  }
  if (updating()) GTEST_SKIP() << "bubble goldens refreshed";
}

TEST(BubbleGolden, WithoutSurfaceTensionTheBurstFrameFails) {
  if (updating()) GTEST_SKIP();
  Scratch s;
  const auto png = render_bubble(s.path(), "scenes/bubble_no_tension.json");
  const Diff d = imgdiff("bubble_burst", png[1], s.path());
  EXPECT_EQ(d.status, 1) << "the no-tension bubble passed with FLIP " << d.flip;
  EXPECT_GT(d.flip, 1.5 * kThreshold);
}
