#include "sim/validation/convergence.h"

#include <cmath>

#include <fmt/format.h>

namespace mpsfx::validation {

std::pair<double, double> mean_and_standard_error(const std::vector<double>& v) {
  if (v.empty()) return {0.0, 0.0};
  double sum = 0;
  for (double x : v) sum += x;
  const double n = static_cast<double>(v.size()), mean = sum / n;
  if (v.size() < 2) return {mean, 0.0};
  double ss = 0;
  for (double x : v) ss += (x - mean) * (x - mean);
  return {mean, std::sqrt(ss / (n - 1) / n)};
}

ObservedOrder observed_order(const double (&q)[3], const double (&se)[3], double r) {
  ObservedOrder o;
  const double d01 = q[0] - q[1], d12 = q[1] - q[2];
  const double s01 = std::hypot(se[0], se[1]), s12 = std::hypot(se[1], se[2]);
  // Exact values (no ensemble: standard errors 0) skip this test; a zero difference is then "not monotone" below.
  if ((s01 > 0 || s12 > 0) && (std::abs(d01) <= 2 * s01 || std::abs(d12) <= 2 * s12)) {
    o.why = fmt::format("differences {:+.4g} +- {:.2g}, {:+.4g} +- {:.2g} (standard errors) not both beyond twice "
                        "their standard error: within the ensemble's scatter", -d01, s01, -d12, s12);
    return o;
  }
  if (d01 * d12 <= 0 || std::abs(d12) >= std::abs(d01)) {
    o.why = fmt::format("differences {:+.4g}, {:+.4g} not monotone and shrinking", -d01, -d12);
    return o;
  }
  o.valid = true;
  o.p = std::log(d01 / d12) / std::log(r);
  o.extrapolated = q[2] + (q[2] - q[1]) / (std::pow(r, o.p) - 1.0);
  return o;
}

}  // namespace mpsfx::validation
