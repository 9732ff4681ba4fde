#pragma once
// Observed order of convergence from three resolutions (a refinement ratio r between them), and the ensemble
// statistics it needs when each level's value is the mean of chaotic runs.
#include <string>
#include <utility>
#include <vector>

namespace mpsfx::validation {

// Mean and standard error of the mean (sample standard deviation / sqrt(n); 0 for fewer than two values).
std::pair<double, double> mean_and_standard_error(const std::vector<double>& v);

struct ObservedOrder {
  bool valid = false;
  double p = 0, extrapolated = 0;  // order and Richardson limit
  std::string why;                 // when not valid
};

// q[0..2]: a quantity at three successive resolutions (coarse to fine), se[0..2] their standard errors (0 where the
// values are exact). The order is p = ln((q0 - q1) / (q1 - q2)) / ln r and the Richardson limit
// q2 + (q2 - q1) / (r^p - 1), given only where both differences lie beyond twice their standard error
// (sqrt(se_a^2 + se_b^2); smaller ones are scatter, not convergence) and are monotone and shrinking.
ObservedOrder observed_order(const double (&q)[3], const double (&se)[3], double r);

}  // namespace mpsfx::validation
