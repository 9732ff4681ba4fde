#pragma once
// Surface tension for MPS, one class per method (selected by "surface_tension.model" in the scene):
//   "nomura2001"        SurfaceTension_Nomura2001: curvature from a particle count (weight 1 inside r_st), the
//                       model of Nomura, Koshizuka, Oka & Obata (2001), J. Nucl. Sci. Technol. 38(12):1057. (That the
//                       bubble-rupture paper the scene reproduces, taken to be Mukai, Kagatsume & Nakagawa 2012, uses
//                       exactly this form is an assumption: the paper was not available here.)
//   "csf_brackbill1992" SurfaceTension_Brackbill1992: continuum surface force, f = sigma kappa grad(c), kappa =
//                       -div(grad c / |grad c|), with Brackbill's density scaling (J. Comput. Phys. 100:335, 1992).
// Both add an acceleration to liquid particles (Brackbill's also to the gas next to them) and limit the time step
// by Brackbill's capillary condition dt < sqrt(rho_avg l0^3 / (2 pi sigma)).
#include <memory>
#include <string>
#include <vector>

#include "sim/mps/solver.h"

namespace mpsfx::mps {

struct SurfaceTensionSettings {
  enum class Model { None, Nomura2001, Brackbill1992 };
  Model model = Model::None;
  double sigma = 0.0728;                 // N/m (2D: force per unit depth)
  std::vector<std::uint16_t> liquid;     // materials that carry the tension (water)
  double radius = 3.1;                   // r_st in units of l0 (<= the solver's largest influence radius)
  double dt_factor = 0.5;                // fraction of the capillary limit
  bool smooth_curvature = true;          // average kappa over neighbouring interface particles
  double surface_threshold = 0.97;       // beta: atmosphere interface where n < beta n0 (the solver's test)
  double re_gradient = 2.1;              // the solver's pressure-gradient radius, l0 (for the delta scale)
  bool pair_mean_density = true;         // the PPE's density weighting (solver ppe_density), for the delta scale
  // nomura2001 at a liquid-gas interface: the first layers of both fluids carry the force, at one acceleration
  // (Both), or the liquid's first layer alone (Liquid, before 2026-12-24). surface_tension.cpp says why.
  enum class InterfaceLayers { Both, Liquid };
  InterfaceLayers interface_layers = InterfaceLayers::Both;
  // csf_brackbill1992 on the free surface: the colour normal's divergence as at the liquid-gas interface (Colour),
  // or the curvature fitted to the outermost particles' positions (Fit). surface_tension.cpp says why and what each
  // does.
  enum class FreeSurfaceCurvature { Colour, Fit };
  FreeSurfaceCurvature free_surface_curvature = FreeSurfaceCurvature::Colour;
};

std::string surface_tension_model_name(SurfaceTensionSettings::Model m);  // "none", "nomura2001", ...

// Fraction of a disk (2D) or ball (3D) of radius re, centred on a circle/sphere of signed curvature kappa (1/R,
// > 0 when the fluid is the inside: a drop), that lies on the fluid side. Exact lens area/volume; 1/2 when flat.
double lens_fraction(int dim, double re, double kappa);
// Inverse of lens_fraction in kappa for |kappa| < 2/re (clamped there).
double curvature_from_fraction(int dim, double re, double fraction);

// Per-particle diagnostics of the last accelerate() (indexed like the particles then), for tests and the cache.
struct InterfaceState {
  std::vector<double> kappa;   // 1/m, 0 off the interface
  std::vector<char> kind;      // 0 none, 1 atmosphere interface (free surface), 2 liquid-gas interface (the liquid),
                               // 3 the other fluid's first layer there (nomura2001, interface_layers both)
  std::vector<Eigen::Vector3d> force;  // acceleration added, m/s^2 (z = 0 in 2D)
};

template <int D>
class SurfaceTension_Nomura2001 final : public ForceModel<D> {
public:
  using Vec = typename ForceModel<D>::Vec;
  SurfaceTension_Nomura2001(SurfaceTensionSettings s, const std::vector<MaterialProps>& mats, double l0);
  std::string name() const override { return "nomura2001"; }
  void accelerate(const ForceContext<D>& ctx, std::vector<Vec>& acc) override;
  double max_dt(const Particles<D>& p, double l0) const override;
  const InterfaceState& state() const { return state_; }
  // Lattice counts with weight 1 inside r_st (self excluded): a full neighbourhood, and a particle in the top row
  // of a flat half-space (the count at which the curvature is zero).
  double full_count() const { return n_full_; }
  double flat_count() const { return n_flat_; }
  double delta_coefficient() const { return g_flat_; }

private:
  SurfaceTensionSettings s_;
  std::vector<char> is_liquid_;  // by material
  std::vector<double> density_;  // by material (walls 0)
  double l0_, rho_avg_, rho_gas_ = 0.0;
  double n_full_ = 0, n_flat_ = 0, n_edge_ = 0, g_flat_ = 0;
  InterfaceState state_;
};

template <int D>
class SurfaceTension_Brackbill1992 final : public ForceModel<D> {
public:
  using Vec = typename ForceModel<D>::Vec;
  SurfaceTension_Brackbill1992(SurfaceTensionSettings s, const std::vector<MaterialProps>& mats, double l0);
  std::string name() const override { return "csf_brackbill1992"; }
  void accelerate(const ForceContext<D>& ctx, std::vector<Vec>& acc) override;
  double max_dt(const Particles<D>& p, double l0) const override;
  const InterfaceState& state() const { return state_; }

private:
  std::vector<char> fit_free_surface_curvature(const ForceContext<D>& ctx, const std::vector<Vec>& m,
                                               const std::vector<char>& on);
  SurfaceTensionSettings s_;
  std::vector<char> is_liquid_;
  double l0_, rho_avg_;
  double n0_st_ = 0;  // sum of w(r, r_st) on the lattice
  InterfaceState state_;
};

// The model named in s (nullptr for None).
template <int D>
std::unique_ptr<ForceModel<D>> make_surface_tension(const SurfaceTensionSettings& s,
                                                    const std::vector<MaterialProps>& mats, double l0);

}  // namespace mpsfx::mps
