// The path tracer against closed-form answers: a diffuse sphere in a uniform environment (furnace), a diffuse plane
// under a rectangular light (Lambert's polygon irradiance), an absorbing slab (Fresnel + Beer–Lambert series), total
// internal reflection at an air layer inside water (nested IOR ratio); plus determinism across thread counts and the
// errors for a camera inside geometry.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>

#include <fmt/format.h>
#include <tbb/global_control.h>

#include "fixtures.h"
#include "render/path_tracer.h"
#include "sim/util/error.h"

using namespace mpsfx;
using namespace mpsfx::render;
using namespace mpsfx::render::test;

namespace {

// Irradiance at x (normal n) from a uniform Lambertian polygon of radiance L (Lambert 1760):
// E = L/2 * sum_i angle(v_i, v_i+1) * n . normalize(v_i x v_i+1), v = corners relative to x.
double polygon_irradiance(const std::vector<Eigen::Vector3d>& corners, const Eigen::Vector3d& x,
                          const Eigen::Vector3d& n, double L) {
  double s = 0.0;
  for (std::size_t i = 0; i < corners.size(); ++i) {
    const Eigen::Vector3d a = (corners[i] - x).normalized(), b = (corners[(i + 1) % corners.size()] - x).normalized();
    s += std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * n.dot(a.cross(b).normalized());
  }
  return 0.5 * L * std::abs(s);
}

// The white furnace: a Lambertian ball of radius 0.5 and albedo `color` under a uniform sky of radiance 1, seen
// from 3 m with a 20 degree field of view, no floor.
Image render_furnace(int spp, int width, int height, const std::string& color, TraceStats& st) {
  const RenderConfig cfg = config(fmt::format(R"({{"spp": {}, "camera": {{"position": [0, 0, 3], "target": [0, 0, 0],
      "fov": 20, "size": [{}, {}]}}, "floor": {{"enabled": false}},
      "lights": [{{"type": "sky", "zenith": [1, 1, 1], "horizon": [1, 1, 1], "ground": [1, 1, 1]}}],
      "materials": {{"ball": {{"preset": "diffuse", "color": {}}}}}}})",
                                              spp, width, height, color),
                                  {{"ball", "elastic"}});
  FrameScene fs;
  add_mesh(fs, cfg, "ball", make_sphere({0, 0, 0}, 0.5f, 48, 96));
  PathTracer pt;
  return pt.render(cfg, fs, &st);
}

}  // namespace

TEST(PathTracer, DiffuseSphereInUniformLightReflectsItsAlbedo) {
  // White furnace: a convex Lambertian object under uniform radiance L has radiance albedo * L everywhere. NEE of
  // the sky and BSDF sampling share the work through MIS; their weights must sum to one.
  TraceStats st;
  const Image img = render_furnace(256, 16, 16, "[0.5, 0.25, 0.75]", st);
  EXPECT_EQ(st.camera_rays, 16u * 16u * 256u);
  EXPECT_NEAR(mean(img, 6, 6, 10, 10, 0), 0.5, 0.01);
  EXPECT_NEAR(mean(img, 6, 6, 10, 10, 1), 0.25, 0.005);
  EXPECT_NEAR(mean(img, 6, 6, 10, 10, 2), 0.75, 0.015);
  EXPECT_FLOAT_EQ(img.at(0, 0)[0], 1.0f);  // the environment itself, seen directly
}

TEST(PathTracer, DiffusePlaneUnderRectangularLightMatchesLambertsFormula) {
  const RenderConfig cfg = config(R"({"spp": 512, "camera": {"position": [1.2, 0.9, 0.4], "target": [0, 0, 0],
      "fov": 2, "size": [8, 8]},
      "floor": {"height": 0, "material": {"preset": "diffuse", "color": [0.5, 0.5, 0.5], "checker_size": 0}},
      "lights": [{"type": "area", "position": [0.1, 1, -0.2], "target": [0.1, 0, -0.2], "size": [0.6, 0.4],
                  "radiance": [3, 2, 1]}]})",
                                  {});
  FrameScene fs;
  fs.floor_height = 0.0f;
  PathTracer pt;
  const Image img = pt.render(cfg, fs);
  std::vector<Eigen::Vector3d> corners;
  for (int i = 0; i < 4; ++i) corners.push_back(cfg.lights[0].corner(i).cast<double>());
  const double E = polygon_irradiance(corners, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY(), 1.0);
  for (int c = 0; c < 3; ++c) {
    const double expected = 0.5 / std::numbers::pi * E * cfg.lights[0].radiance[c];
    EXPECT_NEAR(mean(img, 3, 3, 5, 5, c), expected, 0.015 * expected) << "channel " << c;
  }
}

TEST(PathTracer, AbsorbingSlabMatchesTheFresnelBeerLambertSeries) {
  // Normal incidence on a slab of index n and thickness d in uniform light L = 1: R + (1 - R)^2 t / (1 - R t) with
  // R = ((n - 1) / (n + 1))^2 and t = exp(-sigma d), summing every internal reflection. Run with Russian roulette
  // from the first bounce and from the 64th: both must give the series (roulette is unbiased).
  for (int rr : {1, 64}) {
    const std::string json = R"({"spp": 8192, "max_depth": 64, "russian_roulette_depth": )" + std::to_string(rr) +
                             R"(, "camera": {"position": [0, 0, 2], "target": [0, 0, 0], "fov": 1, "size": [4, 4]},
        "floor": {"enabled": false}, "caustics": true,
        "lights": [{"type": "sky", "zenith": [1, 1, 1], "horizon": [1, 1, 1], "ground": [1, 1, 1]}],
        "materials": {"slab": {"preset": "glass", "ior": 1.5, "absorption": [5, 1, 0]}}})";
    const RenderConfig cfg = config(json, {{"slab", "wall"}});
    FrameScene fs;
    add_mesh(fs, cfg, "slab", make_box({-1, -1, -0.05f}, {1, 1, 0.05f}));
    PathTracer pt;
    const Image img = pt.render(cfg, fs);
    const double R = 0.04;
    for (int c = 0; c < 3; ++c) {
      const double t = std::exp(-cfg.materials[0].absorption[c] * 0.1);
      const double expected = R + (1 - R) * (1 - R) * t / (1 - R * t);
      EXPECT_NEAR(mean(img, 0, 0, 4, 4, c), expected, 0.01 * expected) << "rr " << rr << " channel " << c;
    }
  }
}

TEST(PathTracer, DiffuseFloorUnderAGlassPaneMatchesTheSlabBalance) {
  // A diffuse floor (albedo rho) under an unbounded lossless pane in uniform light L = 1. The pane reflects
  // R(theta) = 2F / (1 + F) of what meets it (all internal reflections summed) and transmits the rest, so the floor's
  // radiance solves Lf = rho (1 - Rbar (1 - Lf)), Rbar the cosine-weighted mean of R over the hemisphere, and the
  // camera, looking straight down through the pane, sees (1 - R(0)) Lf + R(0). Unbiased (caustics on), the path
  // tracer must give it; with caustics off (shadow rays straight through the pane with the same Fresnel factors,
  // internal reflections left out) it must stay within a few percent.
  auto F = [](double c) {
    const double n = 1.5, st = std::sqrt(std::max(0.0, 1 - c * c)) / n, ct = std::sqrt(1 - st * st);
    const double rs = (c - n * ct) / (c + n * ct), rp = (n * c - ct) / (n * c + ct);
    return 0.5 * (rs * rs + rp * rp);
  };
  auto R = [&](double c) { return 2 * F(c) / (1 + F(c)); };
  double rbar = 0.0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) rbar += R((i + 0.5) / n) * 2 * ((i + 0.5) / n) / n;
  const double rho = 0.5, lf = rho * (1 - rbar) / (1 - rho * rbar), expected = (1 - R(1.0)) * lf + R(1.0);
  for (const char* caustics : {"true", "false"}) {
    const RenderConfig cfg = config(std::string(R"({"spp": 1024, "max_depth": 64, "caustics": )") + caustics + R"(,
        "camera": {"position": [0, 2, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov": 2, "size": [8, 8]},
        "lights": [{"type": "sky", "zenith": [1, 1, 1], "horizon": [1, 1, 1], "ground": [1, 1, 1]}],
        "materials": {"pane": {"preset": "glass", "absorption": [0, 0, 0]}},
        "floor": {"height": 0, "extent": 1000,
                  "material": {"preset": "diffuse", "color": [0.5, 0.5, 0.5], "checker_size": 0}}})",
                                    {{"pane", "wall"}});
    FrameScene fs;
    add_mesh(fs, cfg, "pane", make_box({-500, 0.2f, -500}, {500, 0.25f, 500}));
    fs.floor_height = 0.0f;
    PathTracer pt;
    const double got = mean(pt.render(cfg, fs), 0, 0, 8, 8, 1);
    EXPECT_NEAR(got, expected, (std::string(caustics) == "true" ? 0.015 : 0.04) * expected) << "caustics " << caustics;
  }
}

TEST(PathTracer, AirLayerInsideWaterReflectsTotallyBeyondTheCriticalAngle) {
  // The camera is inside a large water sphere and looks at an air layer 60 degrees off its normal. Water to air has
  // a critical angle of asin(1/1.333) = 48.6 degrees, so the layer is a perfect mirror to it: the camera sees the
  // blue upper sky, not the red ground below the layer. (Were the ratio that of air to vacuum, the ray would pass
  // straight through to the red.)
  const RenderConfig cfg = config(R"({"spp": 64, "camera": {"position": [-0.433, 0.25, 0], "target": [0, 0, 0],
      "fov": 1, "size": [4, 4]}, "floor": {"enabled": false},
      "lights": [{"type": "sky", "zenith": [0, 0, 1], "horizon": [0, 0, 1], "ground": [1, 0, 0]}],
      "materials": {"water": {"absorption": [0, 0, 0]}}})",
                                  {{"water", "fluid"}, {"air", "fluid"}});
  FrameScene fs;
  add_mesh(fs, cfg, "water", make_sphere({0, 0, 0}, 3.0f, 64, 128));
  add_mesh(fs, cfg, "air", make_box({-0.5f, -0.2f, -0.5f}, {0.5f, 0.0f, 0.5f}));
  PathTracer pt;
  std::vector<std::string> warnings;
  const Image img = pt.render(cfg, fs, nullptr, &warnings);
  ASSERT_EQ(warnings.size(), 1u);  // the camera starts inside the water, and is told so
  EXPECT_NE(warnings[0].find("frame 0"), std::string::npos);
  EXPECT_NE(warnings[0].find("inside"), std::string::npos);
  EXPECT_GT(mean(img, 0, 0, 4, 4, 2), 0.9);
  EXPECT_LT(mean(img, 0, 0, 4, 4, 0), 0.06);
}

TEST(PathTracer, EveryPixelOfAFrameOfOddSizeIsTracedOncePerSample) {
  // Camera rays go in packets of 4 x 2 pixels inside 16 x 16 tiles: a frame of 19 x 13 leaves partial packets and
  // tiles on two edges. Each pixel is traced exactly spp times (the ray count) and none is left black (the sky
  // is 1 everywhere, the sphere 0.5 of it).
  TraceStats st;
  const Image img = render_furnace(3, 19, 13, "[0.5, 0.5, 0.5]", st);
  EXPECT_EQ(st.camera_rays, 19u * 13u * 3u);
  for (int y = 0; y < 13; ++y)
    for (int x = 0; x < 19; ++x) ASSERT_GT(img.at(x, y)[1], 0.1f) << x << ", " << y;
  EXPECT_FLOAT_EQ(img.at(18, 12)[0], 1.0f);  // the last pixel: sky
}

TEST(PathTracer, ImageIsBitIdenticalForOneAndTwoThreads) {
  const RenderConfig cfg = config(R"({"spp": 4, "camera": {"position": [0, 0.6, 2], "target": [0, 0.2, 0],
      "size": [48, 32]}})",
                                  {{"water", "fluid"}, {"tissue", "elastic"}, {"tool", "wall"}});
  FrameScene fs;
  add_mesh(fs, cfg, "water", make_sphere({-0.3f, 0.2f, 0}, 0.2f, 16, 32));
  add_mesh(fs, cfg, "tissue", make_box({0.0f, 0.0f, -0.1f}, {0.2f, 0.3f, 0.1f}));
  add_mesh(fs, cfg, "tool", make_sphere({0.4f, 0.15f, 0}, 0.15f, 16, 32));
  fs.floor_height = 0.0f;
  std::vector<float> one, two;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    PathTracer pt(EmbreeOptions{1, ""});
    one = pt.render(cfg, fs).rgb;
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    PathTracer pt(EmbreeOptions{2, ""});
    two = pt.render(cfg, fs).rgb;
  }
  ASSERT_EQ(one.size(), two.size());
  EXPECT_EQ(std::memcmp(one.data(), two.data(), one.size() * sizeof(float)), 0);
  // And not trivially: the image has structure.
  float lo = 1e9f, hi = -1e9f;
  for (float v : one) lo = std::min(lo, v), hi = std::max(hi, v);
  EXPECT_GT(hi - lo, 0.2f);
}

TEST(PathTracer, CameraInsideAnOpaqueMeshIsAnErrorNamingTheFrame) {
  const RenderConfig cfg = config(R"({"spp": 1, "camera": {"position": [0, 0, 0], "target": [0, 0, -1],
      "size": [8, 8]}})",
                                  {{"tissue", "elastic"}});
  FrameScene fs;
  fs.frame = 17;
  add_mesh(fs, cfg, "tissue", make_box({-1, -1, -1}, {1, 1, 1}));
  PathTracer pt;
  try {
    pt.render(cfg, fs);
    FAIL() << "camera inside an opaque box accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), "frame 17");
    EXPECT_EQ(e.file(), "tissue.ply");
    EXPECT_NE(e.reason().find("inside"), std::string::npos);
  }
}
