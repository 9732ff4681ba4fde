#pragma once
// Image comparison for `mpsfx imgdiff` and the golden-image tests (both go through compare_images, so a test
// threshold means exactly what the command prints). Metrics act on display values (sRGB-encoded, [0, 1]):
//   flip: mean LDR-FLIP error (render/flip.h), pass when <= threshold;
//   rmse: root-mean-square channel difference (OpenImageIO), pass when <= threshold;
//   psnr: peak signal-to-noise ratio in dB (OpenImageIO), pass when >= threshold.
#include <filesystem>
#include <string>
#include <vector>

#include "render/image.h"

namespace mpsfx::render {

enum class Metric { Flip, Psnr, Rmse };

Metric parse_metric(const std::string& name);  // std::invalid_argument listing the choices
const char* metric_name(Metric m);
double default_threshold(Metric m);            // flip 0.05, psnr 40 dB, rmse 0.01
bool within_threshold(Metric m, double value, double threshold);

struct DiffResult {
  Metric metric = Metric::Flip;
  double value = 0.0;
  double threshold = 0.0;
  bool pass = false;
  int width = 0, height = 0;
  std::vector<float> error_map;  // per pixel in [0, 1]: FLIP error, or the largest channel difference
};

// Throws InputError (naming `test_label`) when the sizes differ.
DiffResult compare_images(const DisplayImage& reference, const DisplayImage& test, Metric metric, double threshold,
                          const std::string& test_label = "test image");
// Reads both files (InputError naming the file when unreadable) and compares them.
DiffResult compare_files(const std::filesystem::path& reference, const std::filesystem::path& test, Metric metric,
                         double threshold);

// The error map as a colour PNG: black (0) -> red -> yellow -> white (1). Atomic.
void write_heatmap(const std::filesystem::path& file, const DiffResult& r);

}  // namespace mpsfx::render
