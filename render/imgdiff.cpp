#include "render/imgdiff.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include "render/flip.h"
#include "sim/util/error.h"

namespace mpsfx::render {

Metric parse_metric(const std::string& name) {
  if (name == "flip") return Metric::Flip;
  if (name == "psnr") return Metric::Psnr;
  if (name == "rmse") return Metric::Rmse;
  throw std::invalid_argument("unknown metric \"" + name + "\"; expected one of \"flip\", \"psnr\", \"rmse\"");
}

const char* metric_name(Metric m) {
  switch (m) {
    case Metric::Flip: return "flip";
    case Metric::Psnr: return "psnr";
    case Metric::Rmse: return "rmse";
  }
  return "?";
}

double default_threshold(Metric m) {
  switch (m) {
    case Metric::Flip: return 0.05;
    case Metric::Psnr: return 40.0;
    case Metric::Rmse: return 0.01;
  }
  return 0.0;
}

bool within_threshold(Metric m, double value, double threshold) {
  return m == Metric::Psnr ? value >= threshold : value <= threshold;
}

static OIIO::ImageBuf to_imagebuf(const DisplayImage& img) {
  OIIO::ImageSpec spec(img.width, img.height, 3, OIIO::TypeDesc::FLOAT);
  OIIO::ImageBuf buf(spec);
  buf.set_pixels(OIIO::ROI(0, img.width, 0, img.height, 0, 1, 0, 3), OIIO::TypeDesc::FLOAT, img.rgb.data());
  return buf;
}

DiffResult compare_images(const DisplayImage& reference, const DisplayImage& test, Metric metric, double threshold,
                          const std::string& test_label) {
  if (reference.width != test.width || reference.height != test.height)
    throw InputError(test_label, "",
                     fmt::format("image is {}x{}, the reference is {}x{}", test.width, test.height, reference.width,
                                 reference.height));
  DiffResult r;
  r.metric = metric;
  r.threshold = threshold;
  r.width = reference.width;
  r.height = reference.height;
  if (metric == Metric::Flip) {
    FlipMap m = ldr_flip(reference, test);
    r.value = m.mean();
    r.error_map = std::move(m.error);
  } else {
    const auto cmp = OIIO::ImageBufAlgo::compare(to_imagebuf(reference), to_imagebuf(test), 1.0f, 1.0f);
    if (cmp.error) throw InputError(test_label, "", "OpenImageIO could not compare the images");
    r.value = metric == Metric::Rmse ? cmp.rms_error : cmp.PSNR;
    r.error_map.resize(static_cast<std::size_t>(r.width) * r.height);
    for (std::size_t i = 0; i < r.error_map.size(); ++i) {
      float d = 0.0f;
      for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(reference.rgb[3 * i + c] - test.rgb[3 * i + c]));
      r.error_map[i] = d;
    }
  }
  r.pass = within_threshold(metric, r.value, threshold);
  return r;
}

DiffResult compare_files(const std::filesystem::path& reference, const std::filesystem::path& test, Metric metric,
                         double threshold) {
  const DisplayImage a = read_display_image(reference);
  const DisplayImage b = read_display_image(test);
  return compare_images(a, b, metric, threshold, test.string());
}

void write_heatmap(const std::filesystem::path& file, const DiffResult& r) {
  std::vector<std::uint8_t> rgb(r.error_map.size() * 3);
  for (std::size_t i = 0; i < r.error_map.size(); ++i) {
    const float e = std::clamp(r.error_map[i], 0.0f, 1.0f);
    // Piecewise-linear black -> red -> yellow -> white: monotone in luminance, so greyscale prints stay readable.
    const float red = std::min(1.0f, 3.0f * e), green = std::clamp(3.0f * e - 1.0f, 0.0f, 1.0f),
                blue = std::clamp(3.0f * e - 2.0f, 0.0f, 1.0f);
    rgb[3 * i] = static_cast<std::uint8_t>(std::lround(255.0f * red));
    rgb[3 * i + 1] = static_cast<std::uint8_t>(std::lround(255.0f * green));
    rgb[3 * i + 2] = static_cast<std::uint8_t>(std::lround(255.0f * blue));
  }
  write_png(file, r.width, r.height, rgb);
}

}  // namespace mpsfx::render
