#include "sim/scene/interfaces.h"

#include <algorithm>

#include <fmt/format.h>

#include "sim/util/error.h"

namespace mpsfx {
namespace {

std::vector<std::string> material_list(const Params& p, const std::string& key, const SceneSpec& s,
                                       const std::vector<std::string>& def) {
  std::vector<std::string> names = def;
  if (p.has(key)) {
    const auto& v = p.raw().at(key);
    if (v.is_string()) names = {v.get<std::string>()};
    else if (v.is_array() && std::all_of(v.begin(), v.end(), [](const auto& e) { return e.is_string(); }))
      names = v.get<std::vector<std::string>>();
    else p.fail(key, "expected a material name or an array of material names");
  }
  p.skip(key);
  if (names.empty()) p.fail(key, "at least one material is required");
  for (const auto& n : names) {
    const int mi = material_index(s, n);
    if (mi < 0 || s.materials[mi].kind == "wall") p.fail(key, fmt::format("no fluid material named \"{}\"", n));
  }
  return names;
}

// The densest fluid is the liquid unless the scene says otherwise; every other fluid is gas.
std::string densest_fluid(const SceneSpec& s) {
  std::string best;
  double rho = -1;
  for (const auto& m : s.materials)
    if (m.kind != "wall" && m.density > rho) { rho = m.density; best = m.name; }
  return best;
}

std::vector<char> mask(const SceneSpec& s, const std::vector<std::string>& names) {
  std::vector<char> out(s.materials.size(), 0);
  for (const auto& n : names) out[material_index(s, n)] = 1;
  return out;
}

}  // namespace

void read_interfaces(const Params& root, SceneSpec& s) {
  const double re_max = std::max({s.solver.re_number_density, s.solver.re_gradient, s.solver.re_laplacian});
  const Params st = root.child_or_empty("surface_tension");
  auto& t = s.surface_tension;
  t.model = st.choice("model", "none", {"none", "nomura2001", "csf_brackbill1992"});
  t.sigma = st.number("sigma", 0.0728, Range::positive());
  t.liquid = material_list(st, "liquid", s, {densest_fluid(s)});
  t.radius = st.number("radius", s.solver.re_laplacian, Range{1.0, 6.0, true, false});
  // A radius beyond the solver's largest influence radius widens the neighbour lists to it (every pass filters its
  // pairs by its own radius, so only the cost changes).
  if (t.model != "none" && t.radius > re_max) s.solver.list_radius = std::max(s.solver.list_radius, t.radius);
  t.dt_factor = st.number("dt_factor", 0.5, Range{0.0, 100.0, true, false});
  t.smooth_curvature = st.boolean("smooth_curvature", true);
  if (st.has("interface_layers") && t.model != "nomura2001")
    st.fail("interface_layers",
            fmt::format("applies to the count model \"nomura2001\" only (the model is \"{}\")", t.model));
  t.interface_layers = st.choice("interface_layers", "both", {"both", "liquid"});
  if (st.has("free_surface_curvature") && t.model != "csf_brackbill1992")
    st.fail("free_surface_curvature",
            fmt::format("applies to the continuum-surface-force model \"csf_brackbill1992\" only (the model is \"{}\")",
                        t.model));
  t.free_surface_curvature = st.choice("free_surface_curvature", "colour", {"colour", "fit"});
  st.finish();

  auto& b = s.bubble;
  b.enabled = root.has("bubble");
  const Params bp = root.child_or_empty("bubble");
  const std::string liq = densest_fluid(s);
  std::vector<std::string> others;
  for (const auto& m : s.materials)
    if (m.kind != "wall" && m.name != liq) others.push_back(m.name);
  b.rupture = bp.choice("rupture", "laplace_capacity", {"laplace_capacity", "none"});
  b.escape = bp.boolean("escape", true);
  b.cluster_link = bp.number("cluster_link", 1.5, Range{0.5, 6.0, false, true});
  if (b.enabled) {
    try {
      b.liquid = material_list(bp, "liquid", s, {liq});
      b.gas = material_list(bp, "gas", s, others);
    } catch (const InputError&) {
      bp.finish();  // a misspelt "gas" is named as the unknown key it is, not as a missing gas
      throw;
    }
    for (const auto& g : b.gas)
      if (std::find(b.liquid.begin(), b.liquid.end(), g) != b.liquid.end())
        bp.fail("gas", fmt::format("\"{}\" is both gas and liquid", g));
  }
  bp.finish();
}

mps::SurfaceTensionSettings surface_tension_settings(const SceneSpec& s) {
  using M = mps::SurfaceTensionSettings::Model;
  mps::SurfaceTensionSettings o;
  const auto& t = s.surface_tension;
  o.model = t.model == "nomura2001" ? M::Nomura2001 : t.model == "csf_brackbill1992" ? M::Brackbill1992 : M::None;
  o.sigma = t.sigma;
  for (const auto& n : t.liquid) o.liquid.push_back(static_cast<std::uint16_t>(material_index(s, n)));
  o.radius = t.radius;
  o.dt_factor = t.dt_factor;
  o.smooth_curvature = t.smooth_curvature;
  o.interface_layers = t.interface_layers == "liquid" ? mps::SurfaceTensionSettings::InterfaceLayers::Liquid
                                                      : mps::SurfaceTensionSettings::InterfaceLayers::Both;
  using Curvature = mps::SurfaceTensionSettings::FreeSurfaceCurvature;
  o.free_surface_curvature = t.free_surface_curvature == "fit" ? Curvature::Fit : Curvature::Colour;
  o.surface_threshold = s.solver.surface_threshold;
  o.re_gradient = s.solver.re_gradient;
  o.pair_mean_density = s.solver.ppe_density == mps::SolverSettings::PpeDensity::PairMean;
  return o;
}

std::vector<char> gas_materials(const SceneSpec& s) { return mask(s, s.bubble.gas); }

mps::WaterScreenSettings water_screen_settings(const SceneSpec& s) {
  mps::WaterScreenSettings o;
  o.gas = mask(s, s.bubble.gas);
  o.liquid = mask(s, s.bubble.liquid);
  o.sigma = s.surface_tension.model == "none" ? 0.0 : s.surface_tension.sigma;
  o.rupture = s.bubble.rupture == "none" ? mps::WaterScreenSettings::Rupture::None
                                         : mps::WaterScreenSettings::Rupture::LaplaceCapacity;
  o.escape = s.bubble.escape;
  o.cluster_link = s.bubble.cluster_link;
  return o;
}

template <int D>
mps::WaterScreen<D>* attach_interface_models(const SceneSpec& s, mps::MpsSolver<D>& solver) {
  if (auto f = mps::make_surface_tension<D>(surface_tension_settings(s), material_props(s), s.l0))
    solver.add_force(std::move(f));
  if (!s.bubble.enabled) return nullptr;
  auto ws = std::make_unique<mps::WaterScreen<D>>(water_screen_settings(s), s.l0);
  auto* raw = ws.get();
  solver.add_force(std::move(ws));
  return raw;
}

template mps::WaterScreen<2>* attach_interface_models<2>(const SceneSpec&, mps::MpsSolver<2>&);
template mps::WaterScreen<3>* attach_interface_models<3>(const SceneSpec&, mps::MpsSolver<3>&);

}  // namespace mpsfx
