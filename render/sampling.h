#pragma once
// Random numbers and sample warps for the path tracer.
//
// CounterRng is counter-based: the k-th number of a (seed, pixel, sample) stream is a hash of those four values,
// not the state after k-1 draws of a shared generator. A pixel's samples are therefore the same whichever thread
// renders it and in whatever order the tiles run, which is what makes images bit-identical for any thread count.
#include <cmath>
#include <cstdint>
#include <numbers>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mpsfx::render {

constexpr float kPi = std::numbers::pi_v<float>;
constexpr float kInvPi = std::numbers::inv_pi_v<float>;

// SplitMix64's finaliser (Steele, Lea & Flood 2014): a bijective 64-bit mix with full avalanche.
inline std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

class CounterRng {
public:
  // `stream` separates independent sequences of one (seed, pixel, sample), e.g. the branches of a split path.
  CounterRng(std::uint64_t seed, std::uint64_t pixel, std::uint32_t sample, std::uint32_t stream = 0)
      : key_(mix64(mix64(seed ^ 0x5851f42d4c957f2dULL) ^ (pixel * 0x9e3779b97f4a7c15ULL)) +
             mix64((static_cast<std::uint64_t>(stream) << 32 | sample) + 0x632be59bd9b4e019ULL)) {}
  // Uniform in [0, 1): 24 random bits, exactly representable as float.
  float next() {
    const std::uint64_t h = mix64(key_ ^ (++counter_ * 0xd1342543de82ef95ULL));
    return static_cast<float>(h >> 40) * 0x1p-24f;
  }
  std::uint32_t count() const { return static_cast<std::uint32_t>(counter_); }
  void skip(std::uint32_t n) { counter_ += n; }  // as if n numbers had been drawn

private:
  std::uint64_t key_;
  std::uint64_t counter_ = 0;
};

// Orthonormal basis around a unit vector (Duff et al., "Building an Orthonormal Basis, Revisited", JCGT 2017).
inline void orthonormal_basis(const Eigen::Vector3f& n, Eigen::Vector3f& t, Eigen::Vector3f& b) {
  const float sign = std::copysign(1.0f, n.z());
  const float a = -1.0f / (sign + n.z());
  const float c = n.x() * n.y() * a;
  t = {1.0f + sign * n.x() * n.x() * a, sign * c, -sign * n.x()};
  b = {c, sign + n.y() * n.y() * a, -n.y()};
}

// Unit vector along v with one division (Eigen's normalized() divides each component: three divisions, a tenth
// of the path tracer's shading time before this); v = 0 stays 0.
inline Eigen::Vector3f unit(const Eigen::Vector3f& v) {
  const float n2 = v.squaredNorm();
  return n2 > 0.0f ? Eigen::Vector3f(v * (1.0f / std::sqrt(n2))) : v;
}

// unit() for a vector already unit to a few rounding errors (a unit vector turned by an orthonormal basis): one
// Newton step for 1/sqrt(|v|^2) from 1, exact to 3e-7 for | |v|^2 - 1 | < 1e-3, without a square root or a division.
// Anything further from unit length takes unit().
inline Eigen::Vector3f unit_near(const Eigen::Vector3f& v) {
  const float n2 = v.squaredNorm();
  if (!(std::abs(n2 - 1.0f) < 1e-3f)) return unit(v);
  return v * (1.5f - 0.5f * n2);
}

// cos and sin of x for |x| <= pi/4: Taylor polynomials to x^10 and x^9, whose remainders there (1e-10, 2e-9) lie
// below float resolution; no range reduction and no libm call.
inline void sincos_quarter(float x, float& c, float& s) {
  const float x2 = x * x;
  s = x * (1.0f + x2 * (-1.0f / 6 + x2 * (1.0f / 120 + x2 * (-1.0f / 5040 + x2 * (1.0f / 362880)))));
  c = 1.0f + x2 * (-0.5f + x2 * (1.0f / 24 + x2 * (-1.0f / 720 + x2 * (1.0f / 40320 + x2 * (-1.0f / 3628800)))));
}

// cos and sin of 2 pi u for u in [0, 1]: the nearest quarter turn, then the polynomials on the rest.
inline void sincos_turn(float u, float& c, float& s) {
  const int q = static_cast<int>(4.0f * u + 0.5f);  // 0..4
  float cq, sq;
  sincos_quarter(2.0f * kPi * (u - 0.25f * static_cast<float>(q)), cq, sq);
  switch (q & 3) {
    case 0: c = cq, s = sq; break;
    case 1: c = -sq, s = cq; break;
    case 2: c = -cq, s = -sq; break;
    default: c = sq, s = -cq; break;
  }
}

// Shirley–Chiu concentric map of the unit square onto the unit disk (area preserving). Both wedges reduce to an
// angle within pi/4 of an axis: phi = (pi/4) (b/a) about +x (or -x), and pi/2 - (pi/4) (a/b) about +y (or -y).
inline Eigen::Vector2f square_to_disk(float u1, float u2) {
  const float a = 2.0f * u1 - 1.0f, b = 2.0f * u2 - 1.0f;
  if (a == 0.0f && b == 0.0f) return {0.0f, 0.0f};
  float c, s;
  if (std::abs(a) > std::abs(b)) {
    sincos_quarter((kPi / 4.0f) * (b / a), c, s);
    return {a * c, a * s};
  }
  sincos_quarter((kPi / 4.0f) * (a / b), c, s);  // cos(pi/2 - d) = sin d, sin(pi/2 - d) = cos d
  return {b * s, b * c};
}

// Cosine-weighted direction about +z; pdf = cos(theta) / pi.
inline Eigen::Vector3f square_to_cosine_hemisphere(float u1, float u2) {
  const Eigen::Vector2f d = square_to_disk(u1, u2);
  return {d.x(), d.y(), std::sqrt(std::max(0.0f, 1.0f - d.squaredNorm()))};
}

// Uniform direction on the sphere; pdf = 1 / (4 pi).
inline Eigen::Vector3f square_to_sphere(float u1, float u2) {
  const float z = 1.0f - 2.0f * u1;
  const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
  float c, sn;
  sincos_turn(u2, c, sn);
  return {r * c, r * sn, z};
}

// Veach's power heuristic with beta = 2.
inline float power_heuristic(float pdf_a, float pdf_b) {
  const float a = pdf_a * pdf_a, b = pdf_b * pdf_b;
  return a + b > 0.0f ? a / (a + b) : 0.0f;
}

}  // namespace mpsfx::render
