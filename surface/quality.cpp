#include "surface/quality.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "surface/mesh_measure.h"

namespace mpsfx::surface {

std::vector<Eigen::Vector3f> shell_ball(int n, double l0, const Eigen::Vector3f& centre) {
  std::vector<Eigen::Vector3f> p;
  for (int k = 0; k < n; ++k) {
    const double r = (k + 0.5) * l0;
    const int m = std::max(1, static_cast<int>(std::lround(4 * M_PI * r * r / (l0 * l0))));
    for (int i = 0; i < m; ++i) {
      const double z = 1 - (2 * i + 1.0) / m, phi = i * M_PI * (3 - std::sqrt(5.0)) + k, s = std::sqrt(1 - z * z);
      p.push_back(centre + Eigen::Vector3f(float(r * s * std::cos(phi)), float(r * s * std::sin(phi)), float(r * z)));
    }
  }
  return p;
}

std::vector<Eigen::Vector3f> lattice_block(int nx, int ny, int nz, double l0, const Eigen::Vector3f& origin) {
  std::vector<Eigen::Vector3f> p;
  p.reserve(std::size_t(nx) * ny * nz);
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k)
        p.push_back(origin + Eigen::Vector3f(float((i + 0.5) * l0), float((j + 0.5) * l0), float((k + 0.5) * l0)));
  return p;
}

std::vector<Eigen::Vector3f> jittered_column(std::size_t target, double l0, double jitter, std::uint32_t seed) {
  const int m = std::max(1, static_cast<int>(std::lround(std::cbrt(static_cast<double>(target) / 2.0))));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(float(-jitter * l0), float(jitter * l0));
  std::vector<Eigen::Vector3f> p;
  p.reserve(std::size_t(2) * m * m * m);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < 2 * m; ++j)
      for (int k = 0; k < m; ++k) {
        const float x = u(rng), y = u(rng), z = u(rng);  // sequenced: the set does not depend on the compiler
        p.emplace_back(float((i + 0.5) * l0) + x, float((j + 0.5) * l0) + y, float((k + 0.5) * l0) + z);
      }
  return p;
}

TopFace top_face(const TriangleMesh& mesh, double face_y, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi,
                 double inset, double l0) {
  TopFace t;
  t.min = 1e300;
  t.max = -1e300;
  double sum = 0.0;
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    const Eigen::Vector3f& p = mesh.positions[i];
    if (p.y() < face_y - l0 || p.y() > face_y + l0 || p.x() < lo.x() + inset || p.x() > hi.x() - inset ||
        p.z() < lo.y() + inset || p.z() > hi.y() - inset)
      continue;
    t.min = std::min(t.min, double(p.y()));
    t.max = std::max(t.max, double(p.y()));
    sum += p.y();
    ++t.vertices;
    if (i < mesh.normals.size()) t.min_normal_y = std::min(t.min_normal_y, double(mesh.normals[i].y()));
  }
  if (t.vertices) t.mean = sum / double(t.vertices);
  return t;
}

double top_face_rms(const TriangleMesh& mesh, double face_y, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi,
                    double inset, double l0) {
  const TopFace t = top_face(mesh, face_y, lo, hi, inset, l0);
  double sum = 0.0;
  for (const Eigen::Vector3f& p : mesh.positions)
    if (p.y() >= face_y - l0 && p.y() <= face_y + l0 && p.x() >= lo.x() + inset && p.x() <= hi.x() - inset &&
        p.z() >= lo.y() + inset && p.z() <= hi.y() - inset)
      sum += (p.y() - t.mean) * (p.y() - t.mean);
  return t.vertices ? std::sqrt(sum / double(t.vertices)) : 0.0;
}

Quality measure_quality(const Reconstructor& rec) {
  const double l0 = rec.l0();
  Quality q;
  auto mesh_of = [&](const std::vector<Eigen::Vector3f>& p) {
    TriangleMesh m = rec.reconstruct({{"water", p}})[0].mesh;
    q.closed = q.closed && check_topology(m).closed_manifold();
    return m;
  };
  {
    const int n = 12;
    const double R = n * l0;
    const TriangleMesh m = mesh_of(shell_ball(n, l0));
    q.ball_volume_error = std::abs(enclosed_volume(m) / (4.0 / 3.0 * M_PI * R * R * R) - 1.0);
    q.ball_area_error = std::abs(surface_area(m) / (4.0 * M_PI * R * R) - 1.0);
  }
  const int nx = 24, ny = 10;
  const double dx = rec.voxel_size();
  constexpr int kShifts = 5;
  double lo = 1e300, hi = -1e300;
  for (int s = 0; s < kShifts; ++s) {
    const float shift = float(s * dx / kShifts);
    const Eigen::Vector3f origin = Eigen::Vector3f::Constant(shift);
    const TriangleMesh m = mesh_of(lattice_block(nx, ny, nx, l0, origin));
    const TopFace t = top_face(m, ny * l0 + shift, Eigen::Vector2d(shift, shift),
                               Eigen::Vector2d(nx * l0 + shift, nx * l0 + shift), 4 * l0, l0);
    const double offset = (t.mean - (ny * l0 + shift)) / l0;
    if (s == 0) {
      q.flatness = t.range() / l0;
      q.face_offset = offset;
    }
    lo = std::min(lo, offset);
    hi = std::max(hi, offset);
  }
  q.alignment_spread = hi - lo;
  {
    std::vector<Eigen::Vector3f> p = lattice_block(nx, ny, nx, l0);
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(float(-0.2 * l0), float(0.2 * l0));
    for (auto& x : p) {
      const float a = u(rng), b = u(rng), c = u(rng);
      x += Eigen::Vector3f(a, b, c);
    }
    const TriangleMesh m = mesh_of(p);
    q.roughness = top_face_rms(m, ny * l0, Eigen::Vector2d(0, 0), Eigen::Vector2d(nx * l0, nx * l0), 4 * l0, l0) / l0;
  }
  return q;
}

}  // namespace mpsfx::surface
