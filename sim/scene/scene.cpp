#include "sim/scene/scene.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <unordered_map>

#include <fmt/format.h>

#include "sim/scene/interfaces.h"
#include "sim/util/error.h"

namespace mpsfx {
namespace {

Eigen::Vector3d read_vec(const Params& p, const std::string& key, int dim, const Eigen::Vector3d* def = nullptr) {
  if (!p.has(key) && def) {
    p.skip(key);
    return *def;
  }
  const auto v = p.numbers(key, static_cast<std::size_t>(dim));
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  for (int k = 0; k < dim; ++k) out[k] = v[static_cast<std::size_t>(k)];
  return out;
}

BoxSpec read_box(const Params& p, int dim) {
  BoxSpec b;
  b.min = read_vec(p, "min", dim);
  b.max = read_vec(p, "max", dim);
  for (int k = 0; k < dim; ++k)
    if (!(b.max[k] > b.min[k])) p.fail("max", fmt::format("must exceed min in every axis (axis {})", k));
  p.finish();
  return b;
}

mps::SolverSettings read_solver(const Params& p, int dim, double height, double g, double fluid_height) {
  using S = mps::SolverSettings;
  S s;
  s.source = p.choice("pressure_source", "standard", {"standard", "mixed"}) == "mixed"
                 ? S::Source::TanakaMasunaga2010 : S::Source::KoshizukaOka1996;
  s.laplacian = p.choice("laplacian", "standard", {"standard", "higher_order"}) == "higher_order"
                    ? S::Laplacian::KhayyerGotoh2010 : S::Laplacian::KoshizukaOka1996;
  s.linear_solver = p.choice("linear_solver", "iccg", {"iccg", "cg_jacobi", "cg_aggregation", "cholmod"});
  s.tolerance = p.number("tolerance", 1e-8, Range{0.0, 1.0, true, true});
  s.max_iterations = p.integer("max_iterations", 2000, Range::closed(1, 1e7));
  s.mixed_gamma = p.number("mixed_gamma", 0.01, Range::closed(0, 1));
  s.relaxation = p.number("relaxation", 0.2, Range{0.0, 1.0, true, false});
  s.compressibility = p.number("compressibility", 4.5e-10, Range::non_negative());
  s.ppe_density = p.choice("ppe_density", "pair_mean", {"pair_mean", "own"}) == "own" ? S::PpeDensity::Own
                                                                                      : S::PpeDensity::PairMean;
  s.ppe_operator = p.choice("ppe_operator", "laplacian", {"laplacian", "projection"}) == "projection"
                       ? S::PpeOperator::Projection : S::PpeOperator::Laplacian;
  {
    const auto pd = p.choice("projection_density", "velocity", {"velocity", "position", "position_uniform"});
    s.projection_density = pd == "position"           ? S::ProjectionDensity::Position
                           : pd == "position_uniform" ? S::ProjectionDensity::PositionUniform
                                                      : S::ProjectionDensity::Velocity;
  }
  {
    const auto pd =
        p.choice("projection_divergence", "mps", {"mps", "corrected", "corrected_liquid", "corrected_bulk"});
    s.projection_divergence = pd == "corrected" ? S::ProjectionDivergence::Corrected
                              : pd == "corrected_liquid" ? S::ProjectionDivergence::CorrectedLiquid
                              : pd == "corrected_bulk"   ? S::ProjectionDivergence::CorrectedBulk
                                                         : S::ProjectionDivergence::Mps;
  }
  {
    const auto pc = p.choice("projection_closure", "none", {"none", "zero_sum"});
    s.projection_closure = pc == "zero_sum" ? S::ProjectionClosure::ZeroSum : S::ProjectionClosure::None;
  }
  s.projection_closure_fraction = p.number("projection_closure_fraction", 1.0, Range::closed(0, 1));
  s.density_regularisation = p.number("density_regularisation", 0.1, Range::closed(0, 100));
  s.shifting = p.number("shifting", 0.0, Range::closed(0, 1));
  s.density_smoothing_self = p.number("density_smoothing_self", 1.0, Range{0.0, 1e6, false, true});
  s.re_number_density = p.number("re_number_density", 2.1, Range{1.0, 6.0, true, false});
  s.re_gradient = p.number("re_gradient", 2.1, Range{1.0, 6.0, true, false});
  // The mixed source projects with the divergence and gradient (re_gradient): a Laplacian of another radius is
  // not their composition, and the mismatch blew up the 2D dam break at the wall impact (docs/study).
  const double re_lap_default = s.source == S::Source::TanakaMasunaga2010 ? s.re_gradient : (dim == 2 ? 3.1 : 2.1);
  s.re_laplacian = p.number("re_laplacian", re_lap_default, Range{1.0, 6.0, true, false});
  s.surface_threshold = p.number("surface_threshold", 0.97, Range{0.0, 1.0, true, true});
  const auto aux = p.choice("surface_auxiliary", "neighbour_count", {"neighbour_count", "centroid", "none"});
  s.surface_aux = aux == "none" ? S::SurfaceAux::None
                  : aux == "centroid" ? S::SurfaceAux::Centroid : S::SurfaceAux::NeighbourCount;
  s.courant = p.number("courant", 0.2, Range{0.0, 1.0, true, false});
  s.spray_courant = p.number("spray_courant", 0.0, Range::closed(0, 1));
  {
    const auto rule = p.choice("courant_rule", "speed", {"speed", "closing"});
    s.courant_rule = rule == "closing" ? S::CourantRule::Closing : S::CourantRule::Speed;
  }
  s.velocity_scale = p.number("velocity_scale", std::sqrt(2.0 * g * fluid_height), Range::non_negative());
  s.diffusion_number = p.number("diffusion_number", 0.2, Range{0.0, 0.5, true, false});
  s.dt_max = p.number("dt_max", 0.01, Range::positive());
  s.dt_fixed = p.number("dt_fixed", 0.0, Range::non_negative());
  s.collision_distance = p.number("collision_distance", 0.5, Range{0.0, 1.0, false, true});
  s.restitution = p.number("restitution", 0.2, Range::closed(0, 1));
  if (s.courant_rule == S::CourantRule::Closing) {
    // Two particles farther apart than the lists' radius h (at least the largest re) each move at most
    // absolute_courant l0 in a step: they stay collision_distance apart if absolute_courant <= (h/l0 - dc) / 2.
    // That bound (0.8 in 3D) is not enough: a pair first seen at 0.5 l0 meets hard, and the 8k dam break run in
    // one piece threw 1-2 particles out of the tank at 0.8, none at 0.6 or 0.7 (docs/performance.md, session 19).
    const double h = std::max({s.re_number_density, s.re_gradient, s.re_laplacian});
    const double cap = (h - s.collision_distance) / 2;
    s.absolute_courant = p.number("absolute_courant", std::min(0.6, cap), Range{0.0, cap, true, false});
    if (s.spray_courant > 0)
      p.fail("spray_courant", "applies to courant_rule \"speed\" only (under \"closing\", absolute_courant caps "
                              "every particle's step)");
  } else if (p.has("absolute_courant")) {
    p.fail("absolute_courant", "applies to courant_rule \"closing\" only");
  }
  s.clamp_negative_pressure = p.boolean("clamp_negative_pressure", s.ppe_operator != S::PpeOperator::Projection);
  s.max_velocity = p.number("max_velocity", 20.0 * std::sqrt(std::max(g, 1e-6) * height), Range::positive());
  s.reorder_interval = p.integer("reorder_interval", 10, Range::closed(0, 1e6));
  p.finish();
  return s;
}

}  // namespace

std::string file_safe_name(const std::string& name) {
  std::string s = name.empty() ? std::string("unnamed") : name;
  for (char& c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_')) c = '_';
  return s;
}

SceneSpec load_scene(const std::filesystem::path& file) { return parse_scene(Params::load_file(file.string())); }

SceneSpec parse_scene(const Params& root) {
  SceneSpec s;
  s.file = root.file();
  s.json = root.raw();
  s.name = root.string("name", std::filesystem::path(root.file()).stem().string());
  // The default output folder is out/<name>: "." or ".." would put it in out/ itself or beside it.
  // The name also names files and stands in chart scripts: no control characters (a line break in it ended a
  // gnuplot string and began a command line, a review found).
  const bool control = std::any_of(s.name.begin(), s.name.end(),
                                   [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; });
  if (s.name.empty() || s.name.find('/') != std::string::npos || s.name == "." || s.name == ".." || control)
    root.fail("name", "must be a non-empty name without '/' or control characters, and not \".\" or \"..\"");
  s.dimension = root.integer("dimension", Range::closed(2, 3));
  const int D = s.dimension;
  s.l0 = root.number("l0", Range::positive());
  Eigen::Vector3d gdef = Eigen::Vector3d::Zero();
  gdef[1] = -9.81;
  s.gravity = read_vec(root, "gravity", D, &gdef);
  s.domain = read_box(root.child("domain"), D);

  const Params time = root.child("time");
  s.end_time = time.number("end", Range::positive());
  s.fps = time.number("fps", 30.0, Range{0.0, 10000.0, true, false});
  time.finish();

  const Params mats = root.child("materials");
  for (const auto& name : mats.keys()) {
    const Params m = mats.child(name);
    MaterialSpec ms;
    ms.name = name;
    ms.kind = m.choice("kind", "fluid", {"fluid"});
    ms.density = m.number("density", Range::positive());
    ms.viscosity = m.number("viscosity", 0.0, Range::non_negative());
    m.finish();
    s.materials.push_back(ms);
  }
  if (s.materials.empty()) mats.fail("", "at least one material is required");

  const auto fluids = root.objects("fluid");
  for (const auto& f : fluids) {
    FluidBlock b;
    b.material = f.string("material");
    const int mi = material_index(s, b.material);
    if (mi < 0) f.fail("material", fmt::format("no material named \"{}\" in /materials", b.material));
    if (f.has("sphere") == f.has("box")) f.fail("box", "give exactly one of \"box\" and \"sphere\"");
    if (f.has("box")) {
      b.box = read_box(f.child("box"), D);
    } else {
      const Params sp = f.child("sphere");
      b.shape = FluidBlock::Shape::Sphere;
      b.center = read_vec(sp, "center", D);
      b.radius = sp.number("radius", Range::positive());
      sp.finish();
      for (int k = 0; k < D; ++k) {
        b.box.min[k] = b.center[k] - b.radius;
        b.box.max[k] = b.center[k] + b.radius;
      }
    }
    Eigen::Vector3d zero = Eigen::Vector3d::Zero();
    b.velocity = read_vec(f, "velocity", D, &zero);
    f.finish();
    s.fluids.push_back(b);
  }

  const double re_n = root.child_or_empty("solver").number("re_number_density", 2.1, Range{1.0, 6.0, true, false});
  const auto walls = root.objects("walls");
  for (std::size_t i = 0; i < walls.size(); ++i) {
    const Params& w = walls[i];
    WallBlock b;
    b.name = w.string("name", fmt::format("wall{}", i));
    b.shape = w.choice("shape", {"tank", "box"}) == "tank" ? WallBlock::Shape::Tank : WallBlock::Shape::Box;
    b.box.min = read_vec(w, "min", D);
    b.box.max = read_vec(w, "max", D);
    for (int k = 0; k < D; ++k)
      if (!(b.box.max[k] > b.box.min[k])) w.fail("max", fmt::format("must exceed min in every axis (axis {})", k));
    b.open_top = w.boolean("open_top", true);
    if (b.shape == WallBlock::Shape::Box && w.has("open_top")) w.fail("open_top", "only a tank has an open top");
    b.layers = w.integer("layers", static_cast<int>(std::ceil(re_n - 1e-9)), Range::closed(2, 20));
    b.slip = w.boolean("slip", false);
    w.finish();
    for (const auto& m : s.materials)
      if (m.name == b.name) w.fail("name", "a wall and a material share this name");
    for (const auto& o : s.walls)
      if (o.name == b.name) w.fail("name", fmt::format("another wall is named \"{}\" (walls are told apart by name: their "
                                                       "particles, meshes and guards)", b.name));
    s.walls.push_back(b);
  }
  // Names become file names (file_safe_name): two that map to one file would overwrite each other's meshes, and a
  // fluid's "solid_..." file would be read as a wall's.
  {
    std::unordered_map<std::string, std::string> owner;  // file stem -> the name that has it
    auto claim = [&](const std::string& stem, const std::string& name, const Params& at, std::string_view key) {
      const auto [it, fresh] = owner.emplace(stem, name);
      if (!fresh)
        at.fail(key, fmt::format("its output files would be named \"{}_NNNN\", as those of \"{}\" (in file names every "
                                 "character other than a letter, a digit, '-' and '_' becomes '_'); rename one",
                                 stem, it->second));
    };
    for (const auto& m : s.materials) {
      const std::string stem = file_safe_name(m.name);
      if (stem.rfind("solid_", 0) == 0)
        mats.fail(m.name, "a material's name may not begin with \"solid_\" (meshes named solid_* are walls')");
      claim(stem, m.name, mats, m.name);
    }
    for (std::size_t i = 0; i < s.walls.size(); ++i)
      claim("solid_" + file_safe_name(s.walls[i].name), "wall " + s.walls[i].name, walls[i], "name");
  }
  for (const auto& w : s.walls) s.materials.push_back({w.name, "wall", 0.0, 0.0});

  const double height = s.domain.max[1] - s.domain.min[1];
  double ylo = std::numeric_limits<double>::max(), yhi = -ylo;
  for (const auto& f : s.fluids) { ylo = std::min(ylo, f.box.min[1]); yhi = std::max(yhi, f.box.max[1]); }
  const double fluid_height = s.fluids.empty() ? 0.0 : yhi - ylo;
  s.solver = read_solver(root.child_or_empty("solver"), D, height, s.gravity.norm(), fluid_height);
  read_interfaces(root, s);
  root.skip("surface");
  root.skip("render");
  root.finish();

  // Size guard: a typo in l0 must not exhaust memory.
  double vol = 1.0;
  for (int k = 0; k < D; ++k) vol *= (s.domain.max[k] - s.domain.min[k]) / s.l0;
  if (vol > 5e8) root.fail("l0", fmt::format("domain holds ~{:.3g} lattice sites; l0 is too small", vol));
  if (s.fluids.empty()) root.fail("fluid", "at least one fluid block is required");
  // And the other way: a fluid block thinner than l0 would hold no particle (a typo of a few orders).
  for (std::size_t b = 0; b < s.fluids.size(); ++b)
    for (int k = 0; k < D; ++k) {
      const double extent = s.fluids[b].box.max[k] - s.fluids[b].box.min[k];
      if (extent < s.l0)
        root.fail("l0", fmt::format("l0 = {:g} m exceeds fluid block {} ({}) along {}: {:g} m; it would hold no "
                                    "particle",
                                    s.l0, b, s.fluids[b].material, "xyz"[k], extent));
    }
  return s;
}

int material_index(const SceneSpec& s, const std::string& name) {
  for (std::size_t i = 0; i < s.materials.size(); ++i)
    if (s.materials[i].name == name) return static_cast<int>(i);
  return -1;
}

std::vector<mps::MaterialProps> material_props(const SceneSpec& s) {
  double rho_ref = 0.0;
  for (const auto& m : s.materials)
    if (m.kind != "wall") rho_ref = std::max(rho_ref, m.density);
  std::vector<mps::MaterialProps> out;
  for (const auto& m : s.materials) {
    mps::MaterialProps p;
    p.name = m.name;
    p.is_wall = m.kind == "wall";
    p.density = p.is_wall ? rho_ref : m.density;
    p.viscosity = m.viscosity;
    p.gas = s.bubble.enabled && std::find(s.bubble.gas.begin(), s.bubble.gas.end(), m.name) != s.bubble.gas.end();
    for (const auto& w : s.walls)
      if (w.name == m.name) p.slip = w.slip;
    out.push_back(p);
  }
  return out;
}

namespace {

// Lattice site k <-> position (k + 1/2) l0, per axis.
struct SiteKey {
  long k[3];
  bool operator==(const SiteKey& o) const { return k[0] == o.k[0] && k[1] == o.k[1] && k[2] == o.k[2]; }
};
struct SiteHash {
  std::size_t operator()(const SiteKey& s) const {
    return std::hash<long>()(s.k[0] * 73856093L ^ s.k[1] * 19349663L ^ s.k[2] * 83492791L);
  }
};

// Sites whose centre lies in [lo, hi] (with a tolerance for boxes given on lattice lines).
void site_range(double lo, double hi, double l0, long& a, long& b) {
  a = static_cast<long>(std::ceil(lo / l0 - 0.5 - 1e-9));
  b = static_cast<long>(std::floor(hi / l0 - 0.5 + 1e-9));
}

}  // namespace

template <int D>
mps::Particles<D> build_particles(const SceneSpec& s) {
  using Vec = Eigen::Matrix<double, D, 1>;
  struct Site { Vec v; ParticleType t; std::uint16_t m; std::size_t order; std::size_t block = 0; };
  std::unordered_map<SiteKey, Site, SiteHash> sites;
  std::size_t order = 0;
  const double l0 = s.l0;
  auto pos = [&](const SiteKey& k) {
    Vec x;
    for (int d = 0; d < D; ++d) x[d] = (double(k.k[d]) + 0.5) * l0;
    return x;
  };
  auto for_sites = [&](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, auto&& f) {
    long a[3] = {0, 0, 0}, b[3] = {0, 0, 0};
    for (int d = 0; d < D; ++d) site_range(lo[d], hi[d], l0, a[d], b[d]);
    for (long z = a[2]; z <= b[2]; ++z)
      for (long y = a[1]; y <= b[1]; ++y)
        for (long x = a[0]; x <= b[0]; ++x) f(SiteKey{{x, y, z}});
  };

  for (std::size_t b = 0; b < s.fluids.size(); ++b) {
    const auto& f = s.fluids[b];
    const auto m = static_cast<std::uint16_t>(material_index(s, f.material));
    for_sites(f.box.min, f.box.max, [&](const SiteKey& k) {
      if (f.shape == FluidBlock::Shape::Sphere && (pos(k) - f.center.head<D>()).norm() > f.radius * (1 + 1e-9)) return;
      Site site{f.velocity.head<D>(), ParticleType::Fluid, m, order++, b};
      sites.insert_or_assign(k, site);
    });
  }
  for (const auto& w : s.walls) {
    const auto m = static_cast<std::uint16_t>(material_index(s, w.name));
    const double t = w.layers * l0;
    Eigen::Vector3d lo = w.box.min, hi = w.box.max;
    if (w.shape == WallBlock::Shape::Tank) {
      for (int d = 0; d < D; ++d) { lo[d] -= t; hi[d] += t; }
      if (w.open_top) hi[1] = w.box.max[1];
    }
    for_sites(lo, hi, [&](const SiteKey& k) {
      const Vec x = pos(k);
      double depth;  // distance into the wall from the face the fluid sees
      if (w.shape == WallBlock::Shape::Tank) {
        depth = 0.0;
        for (int d = 0; d < D; ++d) depth = std::max({depth, w.box.min[d] - x[d], x[d] - w.box.max[d]});
        if (depth <= 0.0) return;  // inside the tank
      } else {
        depth = std::numeric_limits<double>::infinity();
        for (int d = 0; d < D; ++d) depth = std::min({depth, x[d] - w.box.min[d], w.box.max[d] - x[d]});
        if (depth > t) return;  // hollow core: deeper sites never reach a fluid particle
      }
      const ParticleType type = depth < l0 ? ParticleType::Wall : ParticleType::DummyWall;
      sites.insert_or_assign(k, Site{Vec::Zero(), type, m, order++});
    });
  }

  // Deterministic order: by creation order of the surviving site.
  std::vector<std::pair<std::size_t, SiteKey>> keys;
  keys.reserve(sites.size());
  for (const auto& [k, site] : sites) keys.emplace_back(site.order, k);
  std::sort(keys.begin(), keys.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  mps::Particles<D> p;
  for (const auto& [o, k] : keys) {
    const Site& site = sites.at(k);
    const Vec x = pos(k);
    for (int d = 0; d < D; ++d)
      if (site.t == ParticleType::Fluid && (x[d] < s.domain.min[d] || x[d] > s.domain.max[d]))
        throw InputError(s.file, fmt::format("/fluid/{}", site.block), "reaches outside /domain");
    // A tank's guard keeps every fluid particle inside it, but for those above an open rim (WallGuard,
    // sim/mps/solver.h): a fluid site left outside a tank (not taken by its wall layers) would be put onto the
    // tank's face, on the same spot as its neighbours, and the run would blow up in its first steps.
    if (site.t == ParticleType::Fluid)
      for (const auto& w : s.walls) {
        if (w.shape != WallBlock::Shape::Tank || (w.open_top && x[1] > w.box.max[1])) continue;
        for (int d = 0; d < D; ++d)
          if (x[d] < w.box.min[d] || x[d] > w.box.max[d])
            throw InputError(s.file, fmt::format("/fluid/{}", site.block),
                             fmt::format("reaches outside tank \"{}\" along {} (a particle at {:g} m, the tank's "
                                         "inside spans {:g} .. {:g} m); fluid must start inside every tank",
                                         w.name, "xyz"[d], x[d], w.box.min[d], w.box.max[d]));
      }
    p.push_back(x, site.v, site.t, site.m);
  }
  return p;
}

template mps::Particles<2> build_particles<2>(const SceneSpec&);
template mps::Particles<3> build_particles<3>(const SceneSpec&);

}  // namespace mpsfx
