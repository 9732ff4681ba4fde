#include "surface/settings.h"

#include "surface/levelset_particles.h"

#include <fmt/format.h>

namespace mpsfx::surface {

std::string method_name(Method m) { return m == Method::LevelSet ? "levelset" : "mc"; }

std::optional<Method> parse_method(const std::string& s) {
  if (s == "levelset") return Method::LevelSet;
  if (s == "mc") return Method::MarchingCubes;
  return std::nullopt;
}

std::string filter_name(FilterOp::Kind k) {
  switch (k) {
    case FilterOp::Kind::Dilate: return "dilate";
    case FilterOp::Kind::Erode: return "erode";
    case FilterOp::Kind::MeanCurvature: return "mean_curvature";
    case FilterOp::Kind::Laplacian: return "laplacian";
    case FilterOp::Kind::Gaussian: return "gaussian";
    case FilterOp::Kind::Mean: return "mean";
    case FilterOp::Kind::Median: return "median";
  }
  return "?";
}

std::vector<FilterOp> LevelSetSettings::default_filters() {
  // A short mean-curvature flow (t = l0^2/4: two filter steps at the default voxel) removes the dimples between
  // neighbouring spheres of l0 and most of a lattice's moire at that voxel. Chosen by the quality/time chart and
  // the dam-break volume drift (docs/surface.md, `mpsfx study surface`): one step (l0^2/6) leaves a ball's
  // surface bumpy (0.09 l0 from the converged one) and a lattice top 0.056 l0 rough; three (l0^2/3) flatten
  // further but round edges and shrink drops and bubbles more (a 12 x 8 x 10 block 6% small); the earlier
  // default, a dilate/erode closing around the flow, grew splashing fluid by 9% (closing fills the gaps between
  // drops), and larger spheres (1.5 l0) by 14%.
  return {{FilterOp::Kind::MeanCurvature, 0.25}};
}

nlohmann::json to_json(const SurfaceSettings& s) {
  nlohmann::json filters = nlohmann::json::array();
  for (const auto& f : s.levelset.filters) filters.push_back({{"kind", filter_name(f.kind)}, {"amount", f.amount}});
  return {{"method", method_name(s.method)},
          {"voxel", s.voxel},
          {"slab_depth", s.slab_depth},
          {"solid_thickness", s.solid_thickness},
          {"calibrate", s.calibrate},
          {"levelset",
           {{"radius", s.levelset.radius},
            {"filters", filters},
            {"renormalization", s.levelset.renormalization == Renormalization::Weno5 ? "weno5" : "first_order"},
            {"adaptivity", s.levelset.adaptivity}}},
          {"mc", {{"kernel_radius", s.mc.kernel_radius}}}};
}

SurfaceSettings SurfaceSettings::from_params(const Params& p, double l0) {
  SurfaceSettings s;
  const std::string m = p.choice("method", "levelset", {"levelset", "mc"});
  s.method = *parse_method(m);
  s.voxel = p.number("voxel", 0.6, Range{0.0, 4.0, true, false});
  s.slab_depth = p.number("slab_depth", 20.0 * l0, Range::positive());
  s.solid_thickness = p.number("solid_thickness", 2.0 * l0, Range::positive());
  s.calibrate = p.boolean("calibrate", true);

  const Params ls = p.child_or_empty("levelset");
  s.levelset.radius = ls.number("radius", 1.0, Range{0.87, 8.0, false, false});
  s.levelset.adaptivity = ls.number("adaptivity", 0.0, Range::closed(0.0, 1.0));
  s.levelset.renormalization = ls.choice("renormalization", "first_order", {"first_order", "weno5"}) == "weno5"
                                   ? Renormalization::Weno5
                                   : Renormalization::FirstOrder;
  if (ls.has("filters")) {
    s.levelset.filters.clear();
    for (const Params& f : ls.objects("filters")) {
      const std::string op =
          f.choice("op", {"dilate", "erode", "mean_curvature", "laplacian", "gaussian", "mean", "median"});
      FilterOp o;
      if (op == "dilate" || op == "erode") {
        o.kind = op == "dilate" ? FilterOp::Kind::Dilate : FilterOp::Kind::Erode;
        o.amount = f.number("distance", Range{0.0, 8.0, true, false});
      } else if (op == "mean_curvature" || op == "laplacian") {
        o.kind = op == "mean_curvature" ? FilterOp::Kind::MeanCurvature : FilterOp::Kind::Laplacian;
        o.amount = f.number("time", Range{0.0, 4.0, true, false});
      } else {
        o.kind = op == "gaussian" ? FilterOp::Kind::Gaussian
                 : op == "mean"   ? FilterOp::Kind::Mean
                                  : FilterOp::Kind::Median;
        o.amount = f.number("width", Range{0.0, 8.0, true, false});
      }
      f.finish();
      s.levelset.filters.push_back(o);
    }
  } else {
    ls.skip("filters");
  }
  ls.finish();

  const Params mc = p.child_or_empty("mc");
  mc.choice("kernel", "zhu_bridson2005", {"zhu_bridson2005"});
  s.mc.kernel_radius = mc.number("kernel_radius", 1.5, Range{1.0, 6.0, false, false});
  mc.finish();
  p.finish();
  return s;
}

std::string levelset_resolution_problem(const SurfaceSettings& s) {
  if (s.method != Method::LevelSet || s.levelset.radius >= kMinRadiusVoxels * s.voxel) return {};
  return fmt::format("the level-set spheres (radius {:g} l0) would span {:.2f} voxels of {:g} l0; the rasterizer needs "
                     ">= {:g} (a voxel of at most {:.3g} l0, or a larger surface.levelset.radius)",
                     s.levelset.radius, s.levelset.radius / s.voxel, s.voxel, kMinRadiusVoxels,
                     s.levelset.radius / kMinRadiusVoxels);
}

}  // namespace mpsfx::surface
