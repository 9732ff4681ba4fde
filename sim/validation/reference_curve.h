#pragma once
// Reference curves from ../shared/refs/*.csv: '#' lines are comments, the first other line is the header.
#include <filesystem>
#include <string>
#include <vector>

namespace mpsfx::validation {

struct Curve {
  std::vector<double> t, v;
  std::size_t size() const { return t.size(); }
};

// Columns tcol, vcol (0-based); if `quantity` is given, only rows whose first column equals it.
// Throws InputError naming the file if it is missing or has no usable rows.
Curve read_curve(const std::filesystem::path& csv, int tcol, int vcol, const std::string& quantity = "");

// Piecewise-linear interpolation of (t, v) at x, clamped at the ends. t must be increasing.
double interpolate(const std::vector<double>& t, const std::vector<double>& v, double x);

// RMS of sim(ref.t * time_scale) - ref.v over the reference points; sim is sampled at (ts, vs).
double rms_against(const Curve& ref, const std::vector<double>& ts, const std::vector<double>& vs,
                   double time_scale);

// Where the project's reference data lives: $MPSFX_REFS, else ../shared/refs next to the source tree.
std::filesystem::path default_refs_dir();

}  // namespace mpsfx::validation
