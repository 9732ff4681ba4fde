#pragma once
// The mode-2 oscillation of a 2D drop against Lamb's period (issue 5), shared by the tests and
// `mpsfx study bubble --oscillation`: a drop started in the straining flow of its mode 2, the shape moment
// fitted with a damped sinusoid.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/mps/particles.h"
#include "sim/scene/scene.h"

namespace mpsfx::validation {

// Lamb (1932) / Rayleigh: the inviscid mode-n period of a 2D drop (density rho_in, radius R) in a fluid of density
// rho_out, omega^2 = (n^3 - n) sigma / ((rho_in + rho_out) R^3).
double lamb_period_2d(int n, double sigma, double R, double rho_in, double rho_out);

// Least-squares fit of m(t) = exp(-g t) (a sin(w t) + b cos(w t)) + c: a grid search in w (1500 values in
// [w_lo, w_hi]) and g (0 to 10 /s in steps of 0.05), linear in a, b, c. The damped period 2 pi / w, g, and the rms
// residual relative to the rms signal (1 for an empty or all-zero series). g is never negative: a growing
// oscillation fits badly (large residual). `pinned`: the best w is at an end of the window, so the window holds no
// period to speak of. undamped_period is 2 pi / sqrt(w^2 + g^2), the natural period of a damped oscillator with the
// fitted w and g (what an inviscid theory's period compares with once damping is large against w).
struct DampedFit {
  double period = 0, damping = 0, residual = 1, undamped_period = 0;
  bool pinned = false;
};
DampedFit fit_damped_oscillation(const std::vector<double>& t, const std::vector<double>& m, double w_lo, double w_hi);

// Second-moment difference <x^2> - <y^2> of the fluid particles (of `material` only, when >= 0) about their
// centroid: zero for a circle, the amplitude of the mode-2 shape oscillation otherwise (R^2 a for the shape
// r = R (1 + a cos 2 theta)).
double mode2_moment(const mps::Particles<2>& p, int material = -1);

// A 2D drop of fluid "inner" (radius R at the origin, density rho_in, viscosity mu_in) inside fluid "outer"
// (rho_out, mu_out) filling a closed square tank [-L, L]^2 (zero gravity, no free surface), tension sigma between
// them. The outer fluid carries the tension's colour ("liquid": outer), as walls do, so the walls meet the liquid
// and are no interface. ppe: "laplacian" (the MPS Laplacian PPE, mixed source, re_laplacian 3.1) or "projection"
// (the exact projection with the position correction, shifting 0.1 and CHOLMOD); max_velocity and velocity_scale
// are set from the capillary speed sqrt(sigma / (rho_in R)).
nlohmann::json two_fluid_drop_json(double l0, double R, double L, double sigma, double rho_in, double mu_in,
                                   double rho_out, double mu_out, const std::string& model, const std::string& ppe);

// `drop` (a two_fluid_drop_json scene) with its solver block replaced by `solver` (a scene's), keeping the drop's
// max_velocity and velocity_scale (the bubble scenes' are set for buoyancy, not for capillary speeds). Every other
// key comes from `solver` as it is, dimensional ones (dt_max, dt_fixed, compressibility) included.
nlohmann::json with_solver(nlohmann::json drop, const nlohmann::json& solver);

struct DropOscillation {
  int drop_particles = 0;
  double R_eq = 0, lamb = 0;  // the particle drop's radius sqrt(N l0^2 / pi), Lamb's period for it
  double error = 0;           // of the fitted (damped) period against Lamb's
  double undamped_error = 0;  // of the fit's undamped period against Lamb's
  DampedFit fit;
  double wall_seconds = 0;
  std::string diverged;     // the diagnosis, when the run diverged
  double diverged_at = -1;  // the simulated time it diverged at, s
};

// Runs a drop scene: fluid `drop` oscillating in mode 2 inside fluid `around`, or free (`around` empty: rho_out =
// 0), with the scene's surface tension sigma. The drop's fluid starts with the straining flow v = eps (x, -y) (the
// rest at rest); the moment of its particles, sampled every 2 ms over 3 Lamb periods, is fitted with a damped
// sinusoid in [w/2, 3w/2]. std::invalid_argument for a scene without the materials, without drop particles or
// without a positive tension.
DropOscillation run_oscillating_drop(const SceneSpec& scene, const std::string& drop = "inner",
                                     const std::string& around = "outer", double eps = 4.0);

}  // namespace mpsfx::validation
