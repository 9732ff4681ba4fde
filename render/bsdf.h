#pragma once
// Scattering functions in a local shading frame (z = surface normal), inlined into the path tracer's inner loop.
//
// Conventions (as in pbrt-v4): directions point away from the surface; f() is the BSDF value (radiance transport,
// so refraction carries the 1/eta'^2 factor); sample() returns weight = f |cos theta_i| / pdf. Opaque BSDFs expect
// wo.z > 0 (callers turn the normal towards the viewer). Dielectrics keep the normal on the outside of the volume:
// wo.z < 0 means the viewer is inside, and `eta` is n_inside / n_outside.
//
// Microfacet models: Trowbridge–Reitz (GGX) distribution with the height-correlated Smith masking term (Heitz 2014),
// visible-normal sampling (Heitz 2018), refraction after Walter et al. 2007; glossy diffuse after Ashikhmin & Shirley
// 2000 (their energy-coupled diffuse term under a dielectric specular coat).
#include <algorithm>
#include <cmath>

#include <Eigen/Core>

#include "render/material.h"
#include "render/sampling.h"

namespace mpsfx::render {

namespace ggx {

inline float tan2_theta(const Eigen::Vector3f& w) {
  const float c2 = w.z() * w.z();
  return std::max(0.0f, 1.0f - c2) / c2;
}

inline float D(const Eigen::Vector3f& wm, float alpha) {
  const float c2 = wm.z() * wm.z();
  if (c2 <= 0.0f) return 0.0f;
  const float a2 = alpha * alpha;
  const float d = c2 * (a2 - 1.0f) + 1.0f;
  return a2 / (kPi * d * d);
}

inline float lambda(const Eigen::Vector3f& w, float alpha) {
  const float t2 = tan2_theta(w);
  if (!std::isfinite(t2)) return 0.0f;
  return 0.5f * (std::sqrt(1.0f + alpha * alpha * t2) - 1.0f);
}

inline float G1(const Eigen::Vector3f& w, float alpha) { return 1.0f / (1.0f + lambda(w, alpha)); }
inline float G(const Eigen::Vector3f& wo, const Eigen::Vector3f& wi, float alpha) {
  return 1.0f / (1.0f + lambda(wo, alpha) + lambda(wi, alpha));
}

// cos(theta) (1 + 2 lambda(w)) = sqrt(cos^2 + alpha^2 sin^2) for cos(theta) > 0: the form in which the masking
// terms below share their divisions. With S_o, S_i of wo and wi (both above the surface),
//   G(wo, wi) = 2 c_o c_i / (S_o c_i + S_i c_o),   G1(wo) = 2 c_o / (S_o + c_o).
inline float smith_S(float cos_theta, float alpha) {
  const float c2 = cos_theta * cos_theta;
  return std::sqrt(c2 + alpha * alpha * std::max(0.0f, 1.0f - c2));
}

// D(wm) for the half vector h = wo + wi of a reflection, unnormalised (|h|^2 = h2, h.z = hz): no square root.
inline float D_half(float hz, float h2, float alpha) {
  const float a2 = alpha * alpha;
  const float q = hz * hz * (a2 - 1.0f) + h2;
  return a2 * h2 * h2 / (kPi * q * q);
}

// Density of visible normals seen from w (normalised over wm).
inline float D_visible(const Eigen::Vector3f& w, const Eigen::Vector3f& wm, float alpha) {
  const float cw = std::abs(w.z());
  if (cw == 0.0f) return 0.0f;
  return G1(w, alpha) / cw * D(wm, alpha) * std::abs(w.dot(wm));
}

// Heitz 2018: sample a visible normal for a view direction w (flipped into the upper hemisphere).
inline Eigen::Vector3f sample_visible(Eigen::Vector3f w, float alpha, float u1, float u2) {
  Eigen::Vector3f wh = unit(Eigen::Vector3f(alpha * w.x(), alpha * w.y(), w.z()));
  if (wh.z() < 0.0f) wh = -wh;
  const float len2 = wh.x() * wh.x() + wh.y() * wh.y();
  const Eigen::Vector3f t1 = len2 > 1e-14f ? Eigen::Vector3f(Eigen::Vector3f(-wh.y(), wh.x(), 0.0f) *
                                                             (1.0f / std::sqrt(len2)))
                                           : Eigen::Vector3f(1.0f, 0.0f, 0.0f);
  const Eigen::Vector3f t2 = wh.cross(t1);
  // A uniform point on the unit disk (Heitz samples it in polar form; the concentric map has the same density).
  const Eigen::Vector2f disk = square_to_disk(u1, u2);
  float p1 = disk.x(), p2 = disk.y();
  const float s = 0.5f * (1.0f + wh.z());
  p2 = (1.0f - s) * std::sqrt(std::max(0.0f, 1.0f - p1 * p1)) + s * p2;
  const float pz = std::sqrt(std::max(0.0f, 1.0f - p1 * p1 - p2 * p2));
  const Eigen::Vector3f nh = p1 * t1 + p2 * t2 + pz * wh;
  return unit(Eigen::Vector3f(alpha * nh.x(), alpha * nh.y(), std::max(1e-6f, nh.z())));
}

}  // namespace ggx

// Unpolarised Fresnel reflectance of a dielectric interface; cos_i > 0 on the side where the relative index is
// eta (= n_transmitted / n_incident). Returns 1 under total internal reflection.
inline float fresnel_dielectric(float cos_i, float eta) {
  cos_i = std::clamp(cos_i, -1.0f, 1.0f);
  if (cos_i < 0.0f) {
    eta = 1.0f / eta;
    cos_i = -cos_i;
  }
  const float sin2_t = (1.0f - cos_i * cos_i) / (eta * eta);
  if (sin2_t >= 1.0f) return 1.0f;
  const float cos_t = std::sqrt(std::max(0.0f, 1.0f - sin2_t));
  // r_par = A / B, r_perp = C / D, summed over one division (B, D > 0 here).
  const float A = eta * cos_i - cos_t, B = eta * cos_i + cos_t;
  const float C = cos_i - eta * cos_t, D = cos_i + eta * cos_t;
  const float B2 = B * B, D2 = D * D;
  return 0.5f * (A * A * D2 + C * C * B2) / (B2 * D2);
}

// Fresnel reflectance of a conductor with complex index eta + i k (incident medium of index 1), in the real-valued
// closed form (as in pbrt-v3's FrConductor): std::complex arithmetic would call libgcc's NaN-safe helpers per
// operation without -ffast-math. The three colour channels go through one 4-wide evaluation.
inline Eigen::Array4f fresnel_conductor4(float cos_i, const Eigen::Array4f& eta, const Eigen::Array4f& k) {
  cos_i = std::clamp(cos_i, 0.0f, 1.0f);
  const float c2 = cos_i * cos_i, s2 = 1.0f - c2;
  const Eigen::Array4f eta2 = eta * eta, k2 = k * k;
  const Eigen::Array4f t0 = eta2 - k2 - s2;
  const Eigen::Array4f a2b2 = (t0 * t0 + 4.0f * eta2 * k2).max(0.0f).sqrt();
  const Eigen::Array4f t1 = a2b2 + c2;
  const Eigen::Array4f a = (0.5f * (a2b2 + t0)).max(0.0f).sqrt();
  const Eigen::Array4f t2 = 2.0f * cos_i * a;
  const Eigen::Array4f t3 = c2 * a2b2 + s2 * s2;
  const Eigen::Array4f t4 = t2 * s2;
  // rs = (t1 - t2) / (t1 + t2), rp = rs (t3 - t4) / (t3 + t4): (rs + rp) / 2 = rs t3 / (t3 + t4), one division
  return (t1 - t2) * t3 / ((t1 + t2) * (t3 + t4));
}

inline float fresnel_complex(float cos_i, float eta, float k) {
  return fresnel_conductor4(cos_i, Eigen::Array4f::Constant(eta), Eigen::Array4f::Constant(k))[0];
}

inline Rgb fresnel_conductor(float cos_i, const Rgb& eta, const Rgb& k) {
  const Eigen::Array4f r = fresnel_conductor4(cos_i, Eigen::Array4f(eta[0], eta[1], eta[2], 1.0f),
                                              Eigen::Array4f(k[0], k[1], k[2], 0.0f));
  return {r[0], r[1], r[2]};
}

inline Eigen::Vector3f reflect(const Eigen::Vector3f& wo, const Eigen::Vector3f& n) {
  return -wo + 2.0f * wo.dot(n) * n;
}

// Snell refraction of wi about n (either side); etap receives the relative index actually used.
inline bool refract(const Eigen::Vector3f& wi, Eigen::Vector3f n, float eta, float& etap, Eigen::Vector3f& wt) {
  float cos_i = n.dot(wi);
  if (cos_i < 0.0f) {
    eta = 1.0f / eta;
    cos_i = -cos_i;
    n = -n;
  }
  const float inv_eta = 1.0f / eta;
  const float sin2_t = std::max(0.0f, 1.0f - cos_i * cos_i) * (inv_eta * inv_eta);
  if (sin2_t >= 1.0f) return false;
  const float cos_t = std::sqrt(1.0f - sin2_t);
  wt = -wi * inv_eta + (cos_i * inv_eta - cos_t) * n;
  etap = eta;
  return true;
}

// Probability of following the reflected lobe at a dielectric interface of reflectance F, when one lobe is chosen
// (the path tracer splits the first smooth interfaces instead). Choosing by F itself (pbrt's choice) leaves a dark
// liquid's sky reflection to a few percent of the samples, white speckles at low sample counts; bounding the choice
// to [0.1, 0.9] keeps both lobes sampled (weights F/p and (1 - F)/(1 - p) keep the estimate unbiased). Total
// internal reflection (F = 1) always reflects.
inline float reflect_probability(float F) { return F >= 1.0f ? 1.0f : std::clamp(F, 0.1f, 0.9f); }

struct BsdfSample {
  Eigen::Vector3f wi;
  Rgb weight;         // f |cos| / pdf
  float pdf = 0.0f;   // solid-angle density; for delta lobes the discrete probability of the lobe
  bool delta = false;
  bool transmitted = false;
  float etap = 1.0f;  // relative index crossed (1 for reflection)
};

class Bsdf {
public:
  static constexpr float kDeltaAlpha = 1e-3f;  // below this GGX alpha the lobe is treated as a perfect mirror

  // wo_z: cos(theta_o) of the direction the BSDF will be queried with (lets per-vertex constants be computed once).
  static Bsdf make(const Material& m, const Rgb& albedo, float eta, float wo_z = 1.0f) {
    Bsdf b;
    b.type_ = m.type;
    b.albedo_ = albedo;
    b.alpha_ = m.alpha();
    b.eta_ = eta;
    b.cond_eta_ = m.eta;
    b.cond_k_ = m.k;
    if (m.type == MaterialType::Plastic) {
      b.eta_ = m.ior;
      b.alpha_ = std::max(b.alpha_, 1e-3f);
      const float f0 = (m.ior - 1.0f) / (m.ior + 1.0f);
      b.rs_ = f0 * f0;
      b.kd_ = 28.0f / (23.0f * kPi) * (1.0f - b.rs_);
      b.spec_prob_ = b.plastic_spec_prob(wo_z);
    }
    b.wo_z_ = wo_z;
    if (m.type == MaterialType::Plastic || (m.type == MaterialType::Conductor && !b.is_delta()))
      b.view_ = b.view_terms(wo_z);
    return b;
  }

  bool is_delta() const {
    return (type_ == MaterialType::Conductor || type_ == MaterialType::Dielectric) && alpha_ < kDeltaAlpha;
  }

  Rgb f(const Eigen::Vector3f& wo, const Eigen::Vector3f& wi) const {
    float unused;
    return eval(wo, wi, unused, false);
  }

  float pdf(const Eigen::Vector3f& wo, const Eigen::Vector3f& wi) const {
    float p;
    eval(wo, wi, p, true);
    return p;
  }

  // f(wo, wi), and with want_pdf the density sample() would pick wi with, sharing the work of both.
  Rgb eval(const Eigen::Vector3f& wo, const Eigen::Vector3f& wi, float& pdf, bool want_pdf = true) const {
    pdf = 0.0f;
    switch (type_) {
      case MaterialType::Diffuse:
        if (wo.z() <= 0 || wi.z() <= 0) return Rgb::Zero();
        pdf = wi.z() * kInvPi;
        return albedo_ * kInvPi;
      case MaterialType::Plastic: return plastic_eval(wo, wi, pdf, want_pdf);
      case MaterialType::Conductor: {
        if (is_delta() || wo.z() <= 0 || wi.z() <= 0) return Rgb::Zero();
        const Eigen::Vector3f h = wo + wi;  // wo.wm = |h| / 2 for unit wo, wi
        const float h2 = h.squaredNorm(), d = ggx::D_half(h.z(), h2, alpha_);
        const View v = view(wo);
        pdf = d * v.pdf_scale;
        return d / glossy_denominator(v, wo.z(), wi.z()) *
               fresnel_conductor(0.5f * std::sqrt(h2), cond_eta_, cond_k_);
      }
      case MaterialType::Dielectric:
        if (is_delta()) return Rgb::Zero();
        if (want_pdf) pdf = rough_dielectric_pdf(wo, wi);
        return Rgb::Constant(rough_dielectric_f(wo, wi));
    }
    return Rgb::Zero();
  }

  // Smooth lobes need no tangent frame: split() and sample_delta() take wo with the normal n in any frame (the path
  // tracer passes world coordinates and saves the basis) and return directions in that frame; the local-frame
  // versions pass +z.

  // Both lobes of a smooth dielectric, with weights F and (1 - F) / eta'^2 (no choice made). False under total
  // internal reflection and for any other BSDF.
  bool split(const Eigen::Vector3f& wo, const Eigen::Vector3f& n, BsdfSample& refl, BsdfSample& trans) const {
    if (type_ != MaterialType::Dielectric || !is_delta()) return false;
    const float r = fresnel_dielectric(wo.dot(n), eta_);
    if (!(r < 1.0f)) return false;
    float etap;
    if (!refract(wo, n, eta_, etap, trans.wi)) return false;
    refl.wi = reflect(wo, n);
    refl.weight = Rgb::Constant(r);
    refl.pdf = 1.0f;
    refl.delta = true;
    trans.weight = Rgb::Constant((1.0f - r) / (etap * etap));
    trans.pdf = 1.0f;
    trans.delta = true;
    trans.transmitted = true;
    trans.etap = etap;
    return true;
  }
  bool split(const Eigen::Vector3f& wo, BsdfSample& refl, BsdfSample& trans) const {
    return split(wo, Eigen::Vector3f::UnitZ(), refl, trans);
  }

  // A mirror's reflection, or one lobe of a smooth dielectric chosen by uc. False for other BSDFs.
  bool sample_delta(const Eigen::Vector3f& wo, const Eigen::Vector3f& n, float uc, BsdfSample& s) const {
    if (!is_delta()) return false;
    if (type_ == MaterialType::Dielectric) return smooth_dielectric_sample(wo, n, uc, s);
    const float c = wo.dot(n);
    if (c <= 0) return false;
    s.wi = reflect(wo, n);
    s.pdf = 1.0f;
    s.delta = true;
    s.weight = fresnel_conductor(c, cond_eta_, cond_k_);
    return true;
  }

  // uc picks a lobe, (u1, u2) the direction. Returns false when no direction was produced.
  bool sample(const Eigen::Vector3f& wo, float uc, float u1, float u2, BsdfSample& s) const {
    switch (type_) {
      case MaterialType::Diffuse: {
        if (wo.z() <= 0) return false;
        s.wi = square_to_cosine_hemisphere(u1, u2);
        s.pdf = s.wi.z() * kInvPi;
        if (s.pdf <= 0.0f) return false;
        s.weight = albedo_;
        return true;
      }
      case MaterialType::Plastic: {
        if (wo.z() <= 0) return false;
        if (uc < spec_prob_) {
          s.wi = reflect(wo, ggx::sample_visible(wo, alpha_, u1, u2));
        } else {
          s.wi = square_to_cosine_hemisphere(u1, u2);
        }
        if (s.wi.z() <= 0) return false;
        const Rgb fv = plastic_eval(wo, s.wi, s.pdf, true);
        if (!(s.pdf > 0.0f)) return false;
        s.weight = fv * (s.wi.z() / s.pdf);
        return true;
      }
      case MaterialType::Conductor: {
        if (is_delta()) return sample_delta(wo, Eigen::Vector3f::UnitZ(), uc, s);
        if (wo.z() <= 0) return false;
        const Eigen::Vector3f wm = ggx::sample_visible(wo, alpha_, u1, u2);
        s.wi = reflect(wo, wm);
        if (s.wi.z() <= 0) return false;
        const Rgb fv = eval(wo, s.wi, s.pdf, true);
        if (!(s.pdf > 0.0f)) return false;
        s.weight = fv * (s.wi.z() / s.pdf);
        return true;
      }
      case MaterialType::Dielectric: return is_delta() ? smooth_dielectric_sample(wo, Eigen::Vector3f::UnitZ(), uc, s)
                                                       : rough_dielectric_sample(wo, uc, u1, u2, s);
    }
    return false;
  }

private:
  // Probability of sampling the coat rather than the base, from the coat's reflectance towards the viewer.
  float plastic_spec_prob(float wo_z) const {
    const float fo = fresnel_dielectric(wo_z, eta_);
    const float wd = (1.0f - fo) * std::max(1e-3f, albedo_.maxCoeff());
    return std::clamp(fo / (fo + wd), 0.1f, 0.9f);
  }

  // The glossy lobes' per-view constants (wo.z > 0): S_o of ggx::smith_S, the factor taking D to the visible-normal
  // lobe's density G1(wo) D / (4 c_o) = D / (2 (S_o + c_o)), and the diffuse coupling's p5(c_o). make() computes them
  // for its wo_z; a query from another direction recomputes them.
  struct View {
    float S = 1.0f, pdf_scale = 0.25f, p5 = 1.0f;
  };

  static float p5(float c) {
    const float x = 1.0f - 0.5f * c, x2 = x * x;
    return 1.0f - x2 * x2 * x;
  }

  View view_terms(float c) const {
    View v;
    if (!(c > 0.0f)) return v;
    v.S = ggx::smith_S(c, alpha_);
    v.pdf_scale = 1.0f / (2.0f * (v.S + c));
    v.p5 = p5(c);
    return v;
  }

  View view(const Eigen::Vector3f& wo) const { return wo.z() == wo_z_ ? view_ : view_terms(wo.z()); }

  // D G / (4 c_o c_i) = D / (2 (S_o c_i + S_i c_o)) with G the height-correlated Smith term: this is the
  // denominator.
  float glossy_denominator(const View& v, float co, float ci) const {
    return 2.0f * (v.S * ci + ggx::smith_S(ci, alpha_) * co);
  }

  Rgb plastic_eval(const Eigen::Vector3f& wo, const Eigen::Vector3f& wi, float& pdf, bool want_pdf) const {
    pdf = 0.0f;
    if (wo.z() <= 0 || wi.z() <= 0) return Rgb::Zero();
    const Eigen::Vector3f h = wo + wi;  // wo.wm = |h| / 2 for unit wo, wi
    const float h2 = h.squaredNorm(), d = ggx::D_half(h.z(), h2, alpha_);
    const View v = view(wo);
    const float spec = d * fresnel_dielectric(0.5f * std::sqrt(h2), eta_) / glossy_denominator(v, wo.z(), wi.z());
    const float k = kd_ * p5(wi.z()) * v.p5;  // Ashikhmin & Shirley's diffuse under the coat
    if (want_pdf) pdf = spec_prob_ * d * v.pdf_scale + (1.0f - spec_prob_) * wi.z() * kInvPi;
    return spec + k * albedo_;
  }

  bool smooth_dielectric_sample(const Eigen::Vector3f& wo, const Eigen::Vector3f& n, float uc, BsdfSample& s) const {
    const float r = fresnel_dielectric(wo.dot(n), eta_);
    const float pr = reflect_probability(r);
    s.delta = true;
    if (uc < pr) {
      s.wi = reflect(wo, n);
      s.pdf = pr;
      s.weight = Rgb::Constant(r / pr);
      return true;
    }
    float etap;
    if (!refract(wo, n, eta_, etap, s.wi)) return false;  // r = 1 there; unreachable
    s.pdf = 1.0f - pr;
    s.transmitted = true;
    s.etap = etap;
    s.weight = Rgb::Constant((1.0f - r) / (1.0f - pr) / (etap * etap));
    return true;
  }

  // Generalised half vector of a reflection or refraction pair, facing +z; false for degenerate or back-facing
  // configurations (zero BSDF).
  bool half_vector(const Eigen::Vector3f& wo, const Eigen::Vector3f& wi, Eigen::Vector3f& wm, float& etap) const {
    const float co = wo.z(), ci = wi.z();
    if (co == 0.0f || ci == 0.0f) return false;
    etap = (co * ci > 0.0f) ? 1.0f : (co > 0.0f ? eta_ : 1.0f / eta_);
    wm = wi * etap + wo;
    const float l2 = wm.squaredNorm();
    if (l2 == 0.0f) return false;
    wm /= std::sqrt(l2);
    if (wm.z() < 0.0f) wm = -wm;
    return !(wm.dot(wi) * ci < 0.0f || wm.dot(wo) * co < 0.0f);
  }

  float rough_dielectric_f(const Eigen::Vector3f& wo, const Eigen::Vector3f& wi) const {
    Eigen::Vector3f wm;
    float etap;
    if (!half_vector(wo, wi, wm, etap)) return 0.0f;
    const float F = fresnel_dielectric(wo.dot(wm), eta_);
    const float co = wo.z(), ci = wi.z();
    if (etap == 1.0f && co * ci > 0.0f)
      return ggx::D(wm, alpha_) * ggx::G(wo, wi, alpha_) * F / std::abs(4.0f * ci * co);
    const float d = wi.dot(wm) + wo.dot(wm) / etap;
    const float denom = d * d * ci * co;
    return ggx::D(wm, alpha_) * (1.0f - F) * ggx::G(wo, wi, alpha_) * std::abs(wi.dot(wm) * wo.dot(wm) / denom) /
           (etap * etap);
  }

  float rough_dielectric_pdf(const Eigen::Vector3f& wo, const Eigen::Vector3f& wi) const {
    Eigen::Vector3f wm;
    float etap;
    if (!half_vector(wo, wi, wm, etap)) return 0.0f;
    const float pr = reflect_probability(fresnel_dielectric(wo.dot(wm), eta_));
    if (wo.z() * wi.z() > 0.0f) return ggx::D_visible(wo, wm, alpha_) / (4.0f * std::abs(wo.dot(wm))) * pr;
    const float d = wi.dot(wm) + wo.dot(wm) / etap;
    return ggx::D_visible(wo, wm, alpha_) * std::abs(wi.dot(wm)) / (d * d) * (1.0f - pr);
  }

  bool rough_dielectric_sample(const Eigen::Vector3f& wo, float uc, float u1, float u2, BsdfSample& s) const {
    if (wo.z() == 0.0f) return false;
    const Eigen::Vector3f wm = ggx::sample_visible(wo, alpha_, u1, u2);
    const float pr = reflect_probability(fresnel_dielectric(wo.dot(wm), eta_));
    if (uc < pr) {
      s.wi = reflect(wo, wm);
      if (wo.z() * s.wi.z() <= 0.0f) return false;
    } else {
      float etap;
      if (!refract(wo, wm, eta_, etap, s.wi)) return false;
      if (wo.z() * s.wi.z() >= 0.0f) return false;
      s.transmitted = true;
      s.etap = etap;
    }
    s.pdf = rough_dielectric_pdf(wo, s.wi);
    if (!(s.pdf > 0.0f)) return false;
    s.weight = Rgb::Constant(rough_dielectric_f(wo, s.wi) * std::abs(s.wi.z()) / s.pdf);
    return std::isfinite(s.weight[0]);
  }

  MaterialType type_ = MaterialType::Diffuse;
  Rgb albedo_ = Rgb::Constant(0.8f);
  float alpha_ = 0.0f;
  float eta_ = 1.5f;
  float rs_ = 0.04f;
  float spec_prob_ = 0.5f;
  float kd_ = 0.0f;  // plastic: 28 / (23 pi) (1 - rs)
  float wo_z_ = 1.0f;
  View view_;
  Rgb cond_eta_ = Rgb::Ones(), cond_k_ = Rgb::Zero();
};

}  // namespace mpsfx::render
