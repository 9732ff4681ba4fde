#pragma once
// LDR-FLIP (Andersson, Nilsson, Akenine-Möller, Oskarsson, Åström, Fairchild: "FLIP: A Difference Evaluator for
// Alternating Images", HPG 2020), written from the paper. Per-pixel errors in [0, 1]: 0 where an observer flipping
// between the two images sees no difference. The colour pipeline filters both images with the contrast sensitivity
// functions of the opponent channels (YyCxCz), then compares them in Hunt-adjusted L*a*b* with the HyAB distance;
// the feature pipeline compares edge and point detector responses on the achromatic channel; the feature
// difference raises the colour error to a power below 1.
#include <vector>

#include "render/image.h"

namespace mpsfx::render {

// Pixels per degree of visual angle for an observer `distance_m` from a monitor `width_m` wide with
// `resolution_x` pixels across. The paper's default (0.7 m, 0.7 m, 3840 px) gives about 67 ppd.
double flip_pixels_per_degree(double distance_m = 0.7, double width_m = 0.7, double resolution_x = 3840.0);

struct FlipMap {
  int width = 0, height = 0;
  std::vector<float> error;  // row-major, one value per pixel
  double mean() const;
  double max() const;
};

// Both images must have the same size (std::invalid_argument otherwise).
FlipMap ldr_flip(const DisplayImage& reference, const DisplayImage& test,
                 double pixels_per_degree = flip_pixels_per_degree());

namespace flip_detail {
// Exposed for tests: a separable filter applied with clamp-to-edge borders.
// out(x, y) = sum_{i,j} kx[i] ky[j] in(clamp(x + i - r), clamp(y + j - r)), r = (k.size() - 1) / 2.
std::vector<float> filter_separable(const std::vector<float>& in, int width, int height,
                                    const std::vector<float>& kx, const std::vector<float>& ky);
// The contrast-sensitivity kernel of one opponent channel (0: achromatic, 1: red-green, 2: blue-yellow) as a sum
// of separable terms weight * g(x) g(y); the 2D kernel sums to one.
struct SeparableTerm {
  float weight;
  std::vector<float> g;
};
std::vector<SeparableTerm> csf_kernel(int channel, double pixels_per_degree);
// The HyAB distance between the Hunt-adjusted L*a*b* values of two linear RGB colours (no spatial filtering).
double hunt_hyab(const float rgb_a[3], const float rgb_b[3]);
// Largest Hunt-adjusted HyAB distance of two colours in the RGB cube (that of pure green and pure blue).
double hunt_hyab_max();
}  // namespace flip_detail

}  // namespace mpsfx::render
