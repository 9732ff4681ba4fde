#include "surface/settings.h"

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
  // Spheres of 1.5 l0 already overlap enough to leave only shallow dimples between neighbours; one short
  // mean-curvature flow removes them. A dilate/erode closing around it (the earlier default, with spheres of
  // l0) bought nothing on the chart and cost two band rebuilds. Chosen with radius 1.5 and voxel 0.6 by the
  // quality/time chart (docs/surface.md, `mpsfx study surface`).
  return {{FilterOp::Kind::MeanCurvature, 1.0 / 6.0}};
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
  s.levelset.radius = ls.number("radius", 1.5, Range{0.87, 8.0, false, false});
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

}  // namespace mpsfx::surface
