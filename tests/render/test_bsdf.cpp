// Scattering functions: Fresnel and Snell against their closed forms, and for every glossy/rough lobe the
// consistency of sampling with evaluation (returned pdf = pdf(), weight = f cos / pdf, the pdf integrating to the
// probability of producing a direction, the albedo estimated by importance sampling equal to the albedo by uniform
// sphere integration), reciprocity, and energy bounds.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "render/bsdf.h"
#include "render/sampling.h"

using namespace mpsfx::render;
using Vec3 = Eigen::Vector3f;

namespace {

Vec3 dir(float theta_deg, float phi_deg) {
  const float t = theta_deg * kPi / 180.0f, p = phi_deg * kPi / 180.0f;
  return {std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
}

Bsdf make(const std::string& preset, float roughness, float eta = 0.0f) {
  Material m = material_preset(preset);
  m.roughness = roughness;
  return Bsdf::make(m, m.color, eta > 0 ? eta : m.ior);
}

struct Estimates {
  double albedo_is = 0, albedo_uniform = 0, pdf_integral = 0, produced = 0;
};

// N importance samples and N stratified uniform-sphere samples for one outgoing direction.
Estimates estimate(const Bsdf& b, const Vec3& wo, int n, int channel = 0) {
  Estimates e;
  CounterRng rng(1, 2, 3);
  for (int i = 0; i < n; ++i) {
    BsdfSample s;
    if (b.sample(wo, rng.next(), rng.next(), rng.next(), s)) {
      e.produced += 1.0;
      e.albedo_is += s.weight[channel];
      // The reported density and weight agree with evaluation.
      const float pdf = b.pdf(wo, s.wi);
      EXPECT_NEAR(s.pdf, pdf, 2e-3f * std::max(1.0f, pdf));
      const float expect_w = b.f(wo, s.wi)[channel] * std::abs(s.wi.z()) / s.pdf;
      EXPECT_NEAR(s.weight[channel], expect_w, 2e-3f * std::max(1.0f, expect_w));
    }
  }
  const int side = static_cast<int>(std::sqrt(static_cast<double>(n)));
  for (int i = 0; i < side; ++i)
    for (int j = 0; j < side; ++j) {
      const Vec3 wi = square_to_sphere((i + rng.next()) / side, (j + rng.next()) / side);
      e.albedo_uniform += b.f(wo, wi)[channel] * std::abs(wi.z()) * 4.0 * std::numbers::pi;
      e.pdf_integral += b.pdf(wo, wi) * 4.0 * std::numbers::pi;
    }
  e.albedo_is /= n;
  e.produced /= n;
  e.albedo_uniform /= side * side;
  e.pdf_integral /= side * side;
  return e;
}

}  // namespace

TEST(Fresnel, DielectricClosedForms) {
  // Normal incidence ((n - 1) / (n + 1))^2, either side; total internal reflection past the critical angle.
  for (float n : {1.333f, 1.5f, 2.4f}) {
    const float r0 = (n - 1) * (n - 1) / ((n + 1) * (n + 1));
    EXPECT_NEAR(fresnel_dielectric(1.0f, n), r0, 1e-6f);
    EXPECT_NEAR(fresnel_dielectric(-1.0f, n), r0, 1e-6f);
    const float crit = std::asin(1.0f / n);
    EXPECT_LT(fresnel_dielectric(-std::cos(crit - 0.01f), n), 1.0f);
    EXPECT_EQ(fresnel_dielectric(-std::cos(crit + 0.01f), n), 1.0f);
  }
  EXPECT_NEAR(fresnel_dielectric(0.0f, 1.5f), 1.0f, 1e-6f);  // grazing
  // Brewster's angle: the parallel component vanishes, R = r_perp^2 / 2.
  const float tb = std::atan(1.5f), tt = std::asin(std::sin(tb) / 1.5f);
  const float rs = std::sin(tb - tt) / std::sin(tb + tt);
  EXPECT_NEAR(fresnel_dielectric(std::cos(tb), 1.5f), 0.5f * rs * rs, 1e-5f);
}

TEST(Fresnel, ConductorNormalIncidenceAndDielectricLimit) {
  const float n = 1.657f, k = 9.224f;
  EXPECT_NEAR(fresnel_complex(1.0f, n, k), ((n - 1) * (n - 1) + k * k) / ((n + 1) * (n + 1) + k * k), 1e-5f);
  for (float c : {1.0f, 0.7f, 0.3f}) EXPECT_NEAR(fresnel_complex(c, 1.5f, 0.0f), fresnel_dielectric(c, 1.5f), 1e-5f);
}

TEST(Refraction, SnellsLawBothWays) {
  const Vec3 wi = dir(40, 30);
  float etap;
  Vec3 wt;
  ASSERT_TRUE(refract(wi, Vec3::UnitZ(), 1.333f, etap, wt));
  EXPECT_FLOAT_EQ(etap, 1.333f);
  EXPECT_NEAR(wt.norm(), 1.0f, 1e-6f);
  const float sin_i = std::sqrt(1 - wi.z() * wi.z()), sin_t = std::sqrt(1 - wt.z() * wt.z());
  EXPECT_NEAR(sin_i, 1.333f * sin_t, 1e-5f);
  EXPECT_LT(wt.z(), 0.0f);
  // Same plane of incidence, opposite side.
  EXPECT_NEAR(std::atan2(wt.y(), wt.x()), std::atan2(-wi.y(), -wi.x()), 1e-5f);
  // Reversibility: light arriving from inside against wt leaves along wi (directions point away from the surface).
  Vec3 back;
  ASSERT_TRUE(refract(wt, Vec3::UnitZ(), 1.333f, etap, back));
  EXPECT_NEAR((back - wi).norm(), 0.0f, 1e-5f);
  EXPECT_NEAR(etap, 1.0f / 1.333f, 1e-6f);
  EXPECT_FALSE(refract(-dir(60, 0), Vec3::UnitZ(), 1.333f, etap, wt));  // 60 deg > critical 48.6 deg inside
}

TEST(SmoothDielectric, SamplesReflectionAndRefractionWithUnbiasedWeights) {
  const Bsdf b = make("water", 0.0f);
  ASSERT_TRUE(b.is_delta());
  const Vec3 wo = dir(30, 0);
  const float F = fresnel_dielectric(wo.z(), 1.333f);
  double reflected = 0, transmitted = 0;
  CounterRng rng(4, 5, 6);
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    BsdfSample s;
    ASSERT_TRUE(b.sample(wo, rng.next(), rng.next(), rng.next(), s));
    EXPECT_TRUE(s.delta);
    if (s.transmitted) transmitted += s.weight[0] * s.etap * s.etap;  // undo the radiance scaling
    else reflected += s.weight[0];
  }
  EXPECT_NEAR(reflected / n, F, 0.01);
  EXPECT_NEAR(transmitted / n, 1.0 - F, 0.01);
}

TEST(GlossyLobes, SamplingMatchesEvaluation) {
  struct Case {
    const char* preset;
    float roughness;
    float theta;
    double min_albedo, max_albedo;
  };
  // Albedo bounds: metals and rough dielectrics lose some energy to single scattering; the glossy diffuse albedo
  // stays below 1 for a white base.
  for (const Case& c : {Case{"metal", 0.3f, 20, 0.8, 1.0}, Case{"metal", 0.6f, 60, 0.65, 1.0},
                        Case{"tissue", 0.4f, 10, 0.3, 1.0}, Case{"tissue", 0.8f, 70, 0.2, 1.0},
                        Case{"wall", 0.6f, 45, 0.3, 1.0}, Case{"diffuse", 0.0f, 30, 0.79, 0.81}}) {
    SCOPED_TRACE(std::string(c.preset) + " roughness " + std::to_string(c.roughness));
    const Bsdf b = make(c.preset, c.roughness);
    const Estimates e = estimate(b, dir(c.theta, 15), 40000);
    EXPECT_NEAR(e.albedo_is, e.albedo_uniform, 0.03 * std::max(0.1, e.albedo_uniform));
    EXPECT_NEAR(e.pdf_integral, e.produced, 0.03);
    EXPECT_GE(e.albedo_is, c.min_albedo);
    EXPECT_LE(e.albedo_is, c.max_albedo);
  }
}

TEST(GlossyLobes, PlasticWithWhiteBaseConservesEnergy) {
  // Ashikhmin & Shirley's coupling keeps the total at or below 1; towards grazing the diffuse part fades faster
  // than the coat's reflection grows, so the albedo drops (to 0.4-0.55 at 80 degrees).
  Material m = material_preset("tissue");
  m.color = Rgb::Ones();
  for (float rough : {0.1f, 0.4f, 1.0f})
    for (float theta : {0.0f, 45.0f, 80.0f}) {
      m.roughness = rough;
      const Bsdf b = Bsdf::make(m, m.color, m.ior);
      const Estimates e = estimate(b, dir(theta, 0), 40000);
      EXPECT_LE(e.albedo_uniform, 1.02) << rough << " " << theta;
      EXPECT_GE(e.albedo_uniform, theta < 60 ? 0.85 : 0.35) << rough << " " << theta;
    }
}

TEST(RoughDielectric, SamplingMatchesEvaluationFromBothSides) {
  for (float theta : {15.0f, 50.0f})
    for (bool inside : {false, true}) {
      SCOPED_TRACE("theta " + std::to_string(theta) + (inside ? " inside" : " outside"));
      const Bsdf b = make("viscoelastic", 0.5f, 1.45f);
      Vec3 wo = dir(theta, 40);
      if (inside) wo.z() = -wo.z();
      const Estimates e = estimate(b, wo, 90000);
      // Radiance-mode BTDFs are scaled by 1/eta'^2, so the "albedo" is not bounded by 1 from inside; the two
      // estimators must agree nonetheless.
      EXPECT_NEAR(e.albedo_is, e.albedo_uniform, 0.04 * e.albedo_uniform);
      EXPECT_NEAR(e.pdf_integral, e.produced, 0.03);
    }
}

TEST(Reciprocity, ReflectionIsSymmetricAndTransmissionScalesWithTheIndexSquared) {
  const Vec3 a = dir(25, 10), b = dir(55, 200);
  for (const char* p : {"metal", "tissue", "diffuse"}) {
    const Bsdf f = make(p, 0.4f);
    const Rgb fab = f.f(a, b), fba = f.f(b, a);
    EXPECT_NEAR(fab[0], fba[0], 1e-4f * std::max(1.0f, fab[0])) << p;
  }
  // Rough dielectric, eta = n_inside / n_outside = 1.5: f(wo, wi) / n(wo side)^2 is symmetric.
  const Bsdf g = make("viscoelastic", 0.4f, 1.5f);
  const Vec3 out = dir(30, 0), in = -dir(35, 10);  // in: below the surface, inside the medium, forward of out
  const float f_oi = g.f(out, in)[0], f_io = g.f(in, out)[0];
  ASSERT_GT(f_oi, 0.0f);
  EXPECT_NEAR(f_oi / 1.0f, f_io / (1.5f * 1.5f), 1e-3f * f_oi);
  const float r_ab = g.f(out, dir(60, 100))[0], r_ba = g.f(dir(60, 100), out)[0];
  EXPECT_NEAR(r_ab, r_ba, 1e-4f * std::max(1.0f, r_ab));
}

TEST(Microfacet, DistributionIsNormalisedOverProjectedArea) {
  // Integral of D(m) cos(theta_m) over the hemisphere = 1, for several roughnesses.
  for (float alpha : {0.05f, 0.2f, 0.7f}) {
    double s = 0.0;
    const int n = 400000;  // uniform in cos theta (d omega = d cos d phi); fine enough for the narrow peak
    for (int i = 0; i < n; ++i) {
      const double ct = (i + 0.5) / n;
      const Vec3 m(static_cast<float>(std::sqrt(1 - ct * ct)), 0.0f, static_cast<float>(ct));
      s += ggx::D(m, alpha) * ct * (2.0 * std::numbers::pi / n);
    }
    EXPECT_NEAR(s, 1.0, 0.01) << alpha;
  }
}
