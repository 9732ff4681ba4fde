// The comparison the golden tests and `mpsfx imgdiff` share: PSNR and RMSE against their definitions, threshold
// semantics, mismatched sizes, heat maps.
#include <gtest/gtest.h>

#include <cmath>

#include "fixtures.h"
#include "render/imgdiff.h"
#include "sim/util/error.h"

using namespace mpsfx;
using namespace mpsfx::render;
using mpsfx::render::test::TempDir;

namespace {
DisplayImage flat(int w, int h, float v) {
  DisplayImage img;
  img.width = w;
  img.height = h;
  img.rgb.assign(static_cast<std::size_t>(w) * h * 3, v);
  return img;
}
}  // namespace

TEST(ImgDiff, RmseAndPsnrOfAConstantOffset) {
  // Every channel off by d: RMSE = d, PSNR = 20 log10(1 / d).
  const DisplayImage a = flat(16, 8, 0.25f), b = flat(16, 8, 0.35f);
  const DiffResult rmse = compare_images(a, b, Metric::Rmse, 0.2);
  EXPECT_NEAR(rmse.value, 0.1, 1e-6);
  EXPECT_TRUE(rmse.pass);
  const DiffResult psnr = compare_images(a, b, Metric::Psnr, 30.0);
  EXPECT_NEAR(psnr.value, 20.0, 1e-4);
  EXPECT_FALSE(psnr.pass);  // psnr must reach the threshold
  EXPECT_TRUE(compare_images(a, b, Metric::Psnr, 19.0).pass);
  EXPECT_FALSE(compare_images(a, b, Metric::Rmse, 0.05).pass);
  for (float e : rmse.error_map) EXPECT_NEAR(e, 0.1f, 1e-6f);
}

TEST(ImgDiff, ThresholdDirections) {
  EXPECT_TRUE(within_threshold(Metric::Flip, 0.01, 0.05));
  EXPECT_FALSE(within_threshold(Metric::Flip, 0.06, 0.05));
  EXPECT_TRUE(within_threshold(Metric::Psnr, 45.0, 40.0));
  EXPECT_FALSE(within_threshold(Metric::Psnr, 35.0, 40.0));
  EXPECT_EQ(parse_metric("psnr"), Metric::Psnr);
  EXPECT_THROW(parse_metric("ssim"), std::invalid_argument);
}

TEST(ImgDiff, MismatchedSizesAreAnInputError) {
  EXPECT_THROW(compare_images(flat(4, 4, 0), flat(5, 4, 0), Metric::Flip, 0.05), InputError);
}

TEST(ImgDiff, FilesAndHeatmap) {
  TempDir dir("imgdiff");
  Image a(20, 10), b(20, 10);
  for (int x = 10; x < 20; ++x)
    for (int y = 0; y < 10; ++y) b.at(x, y)[0] = 1.0f;
  write_png(dir.path() / "a.png", a);
  write_png(dir.path() / "b.png", b);
  const DiffResult same = compare_files(dir.path() / "a.png", dir.path() / "a.png", Metric::Flip, 0.0);
  EXPECT_EQ(same.value, 0.0);
  EXPECT_TRUE(same.pass);
  const DiffResult d = compare_files(dir.path() / "a.png", dir.path() / "b.png", Metric::Flip, 0.05);
  EXPECT_FALSE(d.pass);
  EXPECT_GT(d.error_map[5 * 20 + 18], 0.5f);  // the red half
  EXPECT_LT(d.error_map[5 * 20 + 1], 0.05f);  // the untouched black half, away from the edge
  write_heatmap(dir.path() / "heat.png", d);
  const DisplayImage heat = read_display_image(dir.path() / "heat.png");
  EXPECT_EQ(heat.width, 20);
  EXPECT_GT(heat.at(18, 5)[0], heat.at(1, 5)[0]);
  EXPECT_THROW(compare_files(dir.path() / "a.png", dir.path() / "none.png", Metric::Flip, 0.05), InputError);
}
