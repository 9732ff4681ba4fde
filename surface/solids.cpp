#include "surface/solids.h"

#include <Eigen/Geometry>
#include <fmt/format.h>

#include "sim/cache/cache.h"
#include "sim/util/error.h"
#include "sim/util/params.h"

namespace mpsfx::surface {

namespace {

using V3 = Eigen::Vector3d;

// A planar convex-or-star-shaped face from its corners (fanned from the first), with its own vertices and the
// flat normal. The winding is made to agree with `outward`.
void add_face(TriangleMesh& m, std::vector<V3> corners, const V3& outward) {
  V3 n = V3::Zero();
  for (std::size_t i = 1; i + 1 < corners.size(); ++i) n += (corners[i] - corners[0]).cross(corners[i + 1] - corners[0]);
  if (n.dot(outward) < 0) std::reverse(corners.begin() + 1, corners.end());
  const auto base = static_cast<std::uint32_t>(m.positions.size());
  const Eigen::Vector3f nf = outward.normalized().cast<float>();
  for (const V3& c : corners) {
    m.positions.push_back(c.cast<float>());
    m.normals.push_back(nf);
  }
  for (std::uint32_t i = 1; i + 1 < corners.size(); ++i) m.triangles.push_back({base, base + i, base + i + 1});
}

// Axis-aligned box [lo, hi]; `inward` flips the faces to bound a cavity.
void add_box(TriangleMesh& m, const V3& lo, const V3& hi, bool inward) {
  const double s = inward ? -1.0 : 1.0;
  for (int k = 0; k < 3; ++k)
    for (int side = 0; side < 2; ++side) {
      const int i = (k + 1) % 3, j = (k + 2) % 3;
      std::vector<V3> c(4);
      for (int q = 0; q < 4; ++q) {
        V3 p;
        p[k] = side ? hi[k] : lo[k];
        p[i] = (q == 1 || q == 2) ? hi[i] : lo[i];
        p[j] = (q >= 2) ? hi[j] : lo[j];
        c[q] = p;
      }
      V3 n = V3::Zero();
      n[k] = (side ? 1.0 : -1.0) * s;
      add_face(m, c, n);
    }
}

// Prism of a simple polygon in the x-y plane (counter-clockwise), over z in [z0, z1]; caps given as lists of
// convex pieces that tile the polygon vertex to vertex. `hole` reverses the side faces (a polygon bounding a
// cavity).
void add_prism_sides(TriangleMesh& m, const std::vector<Eigen::Vector2d>& poly, double z0, double z1, bool hole) {
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d a = poly[i], b = poly[(i + 1) % poly.size()];
    const Eigen::Vector2d d = b - a;
    V3 out(d.y(), -d.x(), 0.0);  // right of a counter-clockwise boundary: outside
    if (hole) out = -out;
    add_face(m, {V3(a.x(), a.y(), z0), V3(b.x(), b.y(), z0), V3(b.x(), b.y(), z1), V3(a.x(), a.y(), z1)}, out);
  }
}
void add_caps(TriangleMesh& m, const std::vector<std::vector<Eigen::Vector2d>>& pieces, double z0, double z1) {
  for (const auto& piece : pieces) {
    std::vector<V3> lo, hi;
    for (const auto& p : piece) {
      lo.emplace_back(p.x(), p.y(), z0);
      hi.emplace_back(p.x(), p.y(), z1);
    }
    add_face(m, lo, V3(0, 0, -1));
    add_face(m, hi, V3(0, 0, 1));
  }
}

TriangleMesh tank_3d(const SolidDef& s, double t) {
  TriangleMesh m;
  const V3 lo = s.min, hi = s.max;
  const V3 olo = lo - V3::Constant(t);
  if (!s.open_top) {
    add_box(m, olo, hi + V3::Constant(t), false);
    add_box(m, lo, hi, true);
    return m;
  }
  const V3 ohi(hi.x() + t, hi.y(), hi.z() + t);  // rim flush with the open top
  const double x0 = olo.x(), x1 = lo.x(), x2 = hi.x(), x3 = ohi.x();
  const double z0 = olo.z(), z1 = lo.z(), z2 = hi.z(), z3 = ohi.z();
  const double yb = olo.y(), yi = lo.y(), yt = hi.y();
  // Outside: bottom and four sides.
  add_face(m, {V3(x0, yb, z0), V3(x3, yb, z0), V3(x3, yb, z3), V3(x0, yb, z3)}, V3(0, -1, 0));
  add_face(m, {V3(x0, yb, z0), V3(x0, yt, z0), V3(x0, yt, z3), V3(x0, yb, z3)}, V3(-1, 0, 0));
  add_face(m, {V3(x3, yb, z0), V3(x3, yt, z0), V3(x3, yt, z3), V3(x3, yb, z3)}, V3(1, 0, 0));
  add_face(m, {V3(x0, yb, z0), V3(x3, yb, z0), V3(x3, yt, z0), V3(x0, yt, z0)}, V3(0, 0, -1));
  add_face(m, {V3(x0, yb, z3), V3(x3, yb, z3), V3(x3, yt, z3), V3(x0, yt, z3)}, V3(0, 0, 1));
  // Rim: four trapezoids between the outer and the inner rectangle.
  add_face(m, {V3(x0, yt, z0), V3(x3, yt, z0), V3(x2, yt, z1), V3(x1, yt, z1)}, V3(0, 1, 0));
  add_face(m, {V3(x3, yt, z0), V3(x3, yt, z3), V3(x2, yt, z2), V3(x2, yt, z1)}, V3(0, 1, 0));
  add_face(m, {V3(x3, yt, z3), V3(x0, yt, z3), V3(x1, yt, z2), V3(x2, yt, z2)}, V3(0, 1, 0));
  add_face(m, {V3(x0, yt, z3), V3(x0, yt, z0), V3(x1, yt, z1), V3(x1, yt, z2)}, V3(0, 1, 0));
  // Inside: four walls facing the cavity and its floor.
  add_face(m, {V3(x1, yi, z1), V3(x1, yt, z1), V3(x1, yt, z2), V3(x1, yi, z2)}, V3(1, 0, 0));
  add_face(m, {V3(x2, yi, z1), V3(x2, yt, z1), V3(x2, yt, z2), V3(x2, yi, z2)}, V3(-1, 0, 0));
  add_face(m, {V3(x1, yi, z1), V3(x2, yi, z1), V3(x2, yt, z1), V3(x1, yt, z1)}, V3(0, 0, 1));
  add_face(m, {V3(x1, yi, z2), V3(x2, yi, z2), V3(x2, yt, z2), V3(x1, yt, z2)}, V3(0, 0, -1));
  add_face(m, {V3(x1, yi, z1), V3(x2, yi, z1), V3(x2, yi, z2), V3(x1, yi, z2)}, V3(0, 1, 0));
  return m;
}

TriangleMesh tank_2d(const SolidDef& s, double t) {
  using P = Eigen::Vector2d;
  TriangleMesh m;
  const double x0 = s.min.x() - t, x1 = s.min.x(), x2 = s.max.x(), x3 = s.max.x() + t;
  const double yb = s.min.y() - t, yi = s.min.y(), yt = s.max.y();
  const double z0 = s.min.z(), z1 = s.max.z();
  if (!s.open_top) {
    // A rectangular ring extruded: outer and inner sides, ring-shaped caps of four trapezoids.
    const double yo = yt + t;
    add_prism_sides(m, {P(x0, yb), P(x3, yb), P(x3, yo), P(x0, yo)}, z0, z1, false);
    add_prism_sides(m, {P(x1, yi), P(x2, yi), P(x2, yt), P(x1, yt)}, z0, z1, true);
    add_caps(m,
             {{P(x0, yb), P(x3, yb), P(x2, yi), P(x1, yi)},
              {P(x3, yb), P(x3, yo), P(x2, yt), P(x2, yi)},
              {P(x3, yo), P(x0, yo), P(x1, yt), P(x2, yt)},
              {P(x0, yo), P(x0, yb), P(x1, yi), P(x1, yt)}},
             z0, z1);
    return m;
  }
  // U-shaped cross-section, its outline counter-clockwise with the vertices where the caps' pieces meet.
  const std::vector<P> outline = {P(x0, yb), P(x3, yb), P(x3, yi), P(x3, yt), P(x2, yt),
                                  P(x2, yi), P(x1, yi), P(x1, yt), P(x0, yt), P(x0, yi)};
  add_prism_sides(m, outline, z0, z1, false);
  add_caps(m,
           {{P(x0, yb), P(x3, yb), P(x3, yi), P(x2, yi), P(x1, yi), P(x0, yi)},  // floor (fanned from a corner
            {P(x0, yi), P(x1, yi), P(x1, yt), P(x0, yt)},                        //  off the collinear edge)
            {P(x2, yi), P(x3, yi), P(x3, yt), P(x2, yt)}},
           z0, z1);
  return m;
}

}  // namespace

std::vector<SolidDef> solids_from_scene(const nlohmann::json& scene, const std::string& scene_file, int dimension,
                                        double slab_depth) {
  std::vector<SolidDef> out;
  const Params p = Params::from_json(scene, scene_file);
  const auto walls = p.objects("walls");
  for (std::size_t i = 0; i < walls.size(); ++i) {
    const Params& w = walls[i];
    SolidDef s;
    s.name = w.string("name", fmt::format("wall{}", i));
    s.shape = w.choice("shape", {"tank", "box"}) == "tank" ? SolidDef::Shape::Tank : SolidDef::Shape::Box;
    const auto lo = w.numbers("min", static_cast<std::size_t>(dimension));
    const auto hi = w.numbers("max", static_cast<std::size_t>(dimension));
    for (int k = 0; k < dimension; ++k) {
      s.min[k] = lo[k];
      s.max[k] = hi[k];
      if (!(hi[k] > lo[k])) w.fail("max", fmt::format("must exceed min in every coordinate (axis {})", k));
    }
    if (dimension == 2) {
      s.min.z() = -0.5 * slab_depth;
      s.max.z() = 0.5 * slab_depth;
      s.extruded = true;
    }
    s.open_top = w.boolean("open_top", true);
    out.push_back(s);
  }
  return out;
}

TriangleMesh solid_mesh(const SolidDef& s, double thickness) {
  if (s.shape == SolidDef::Shape::Box) {
    TriangleMesh m;
    add_box(m, s.min, s.max, false);
    return m;
  }
  return s.extruded ? tank_2d(s, thickness) : tank_3d(s, thickness);
}

Eigen::Matrix4d solid_transform(const Manifest& manifest, int frame, const std::string& name) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  const auto& extra = manifest.extra;
  if (!extra.is_object() || !extra.contains("solid_transforms")) return m;
  const auto& all = extra["solid_transforms"];
  const std::string key = std::to_string(frame);
  if (!all.is_object() || !all.contains(key) || !all[key].is_object() || !all[key].contains(name)) return m;
  const auto& v = all[key][name];
  const std::string where = "/extra/solid_transforms/" + key + "/" + name;
  if (!v.is_array() || v.size() != 16) throw InputError("manifest.json", where, "expected 16 numbers (row-major 4x4)");
  for (int i = 0; i < 16; ++i) {
    if (!v[i].is_number()) throw InputError("manifest.json", where, "expected 16 numbers (row-major 4x4)");
    m(i / 4, i % 4) = v[i].get<double>();
  }
  if (m.row(3) != Eigen::RowVector4d(0, 0, 0, 1) || std::abs(m.topLeftCorner<3, 3>().determinant()) < 1e-12)
    throw InputError("manifest.json", where, "not an invertible affine transform (last row must be 0 0 0 1)");
  return m;
}

}  // namespace mpsfx::surface
