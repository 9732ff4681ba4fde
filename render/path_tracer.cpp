#include "render/path_tracer.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <new>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "render/bsdf.h"
#include "render/embree_scene.h"
#include "render/media.h"
#include "render/sampling.h"

namespace mpsfx::render {

namespace {

using Vec3 = Eigen::Vector3f;
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr int kTile = 16;
constexpr int kMaxPassThrough = 64;  // false hits of nested dielectrics per path, a guard against leaky meshes
constexpr int kCoherentDepth = 2;  // delta bounces after which a beam's rays are traced as incoherent (trace_round)

// Sky sampling: a mixture of cosine lobe about +y (most of the sky's light comes from above) and the uniform
// sphere (so the ground and grazing directions keep a density).
constexpr float kSkyCosineShare = 0.75f;

float sky_pdf(const Vec3& d) {
  return kSkyCosineShare * std::max(0.0f, d.y()) * kInvPi + (1.0f - kSkyCosineShare) / (4.0f * kPi);
}

Vec3 sample_sky(float u1, float u2) {
  if (u1 < kSkyCosineShare) {
    const Vec3 l = square_to_cosine_hemisphere(u1 / kSkyCosineShare, u2);
    return {l.x(), l.z(), l.y()};
  }
  return square_to_sphere((u1 - kSkyCosineShare) / (1.0f - kSkyCosineShare), u2);
}

struct Counters {
  std::uint64_t camera = 0, extension = 0, shadow = 0, dropped = 0;
};

struct Ctx {
  const RenderConfig& cfg;
  const SceneBvh& bvh;
  Media camera_media;
  int n_lights = 0;  // area lights + sky
  float p_select = 0.0f;
  float eps = 1e-4f;  // the scene's ray offset; each vertex adds a few ulps of its position (its `eps`)
  bool transmit_shadows = false;  // no caustics: shadow rays pass smooth dielectrics (RenderConfig::caustics)
};

struct Hit {
  bool found = false;
  float t = 0.0f, u = 0.0f, v = 0.0f;
  Vec3 ng;  // Embree's geometric normal, unnormalised, orientation arbitrary
  unsigned geom = 0, prim = 0;
};

// The ray o + t d, t in [0, tmax), no hit yet.
inline void set_ray(RTCRayHit& rh, const Vec3& o, const Vec3& d, float tmax = kInf) {
  rh.ray.org_x = o.x();
  rh.ray.org_y = o.y();
  rh.ray.org_z = o.z();
  rh.ray.dir_x = d.x();
  rh.ray.dir_y = d.y();
  rh.ray.dir_z = d.z();
  rh.ray.tnear = 0.0f;
  rh.ray.tfar = tmax;
  rh.ray.time = 0.0f;
  rh.ray.mask = 0xffffffffu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

inline Hit hit_of(const RTCRayHit& rh) {
  Hit h;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return h;
  h.found = true;
  h.t = rh.ray.tfar;
  h.u = rh.hit.u;
  h.v = rh.hit.v;
  h.ng = {rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z};
  h.geom = rh.hit.geomID;
  h.prim = rh.hit.primID;
  return h;
}

inline Hit intersect(RTCScene scene, const Vec3& o, const Vec3& d, bool coherent, float tmax = kInf) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  RTCRayHit rh;
  set_ray(rh, o, d, tmax);
  rtcIntersect1(scene, &ctx, &rh);
  return hit_of(rh);
}

inline bool occluded(RTCScene scene, const Vec3& o, const Vec3& d, float tmax) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  set_ray(rh, o, d, tmax);
  rtcOccluded1(scene, &ctx, &rh.ray);
  return rh.ray.tfar == -kInf;
}

// Beer–Lambert transmittance over distance t inside material m (t may be infinite).
inline Rgb transmittance(const Material& m, float t) {
  // The three channels through one 4-wide exp (Eigen's, plain arithmetic: the same bits on every x86-64).
  const Eigen::Array4f a(m.absorption[0], m.absorption[1], m.absorption[2], 0.0f);
  const Eigen::Array4f e = (-a * t).exp();  // evaluated first: Eigen's select() works coefficient-wise
  const Eigen::Array4f tr = (a > 0.0f).select(e, Eigen::Array4f::Ones());
  return {tr[0], tr[1], tr[2]};
}

struct LightSample {
  Vec3 wi;
  float dist = kInf;
  Rgb radiance;
  float pdf = 0.0f;  // solid angle, selection included
};

inline bool sample_light(const Ctx& c, const Vec3& p, float us, float u1, float u2, LightSample& ls) {
  const auto& lights = c.cfg.lights;
  const int idx = std::min(static_cast<int>(us * static_cast<float>(c.n_lights)), c.n_lights - 1);
  if (idx < static_cast<int>(lights.size())) {
    const AreaLight& l = lights[idx];
    const Vec3 q = l.center + (u1 - 0.5f) * l.width * l.u + (u2 - 0.5f) * l.height * l.v;
    const Vec3 to = q - p;
    const float d2 = to.squaredNorm();
    if (d2 <= 0.0f) return false;
    const float inv_dist = 1.0f / std::sqrt(d2);
    ls.dist = d2 * inv_dist;
    ls.wi = to * inv_dist;
    const float cos_l = -ls.wi.dot(l.normal);
    if (cos_l <= 0.0f) return false;
    ls.pdf = c.p_select * d2 / (cos_l * l.area());
    ls.radiance = l.radiance;
    return true;
  }
  ls.wi = sample_sky(u1, u2);
  ls.dist = kInf;
  ls.pdf = c.p_select * sky_pdf(ls.wi);
  ls.radiance = c.cfg.sky.radiance(ls.wi);
  return ls.pdf > 0.0f;
}

// Geometric and shading normals at a hit; the geometric normal is turned to the side the vertex normals call
// outside, so the winding of a mesh never decides inside and outside (meshes always carry vertex normals).
inline bool surface_normals(const GeomData& g, const Hit& h, Vec3& ng, Vec3& ns) {
  const float ngl = h.ng.norm();
  if (!(ngl > 0.0f)) return false;
  ng = h.ng * (1.0f / ngl);
  ns = ng;
  if (g.corner_normals) {
    const auto& cn = g.corner_normals[h.prim];
    ns = (1.0f - h.u - h.v) * cn[0].unpack() + h.u * cn[1].unpack() + h.v * cn[2].unpack();
    const float l2 = ns.squaredNorm();
    ns = l2 > 0.0f ? Vec3(ns * (1.0f / std::sqrt(l2))) : ng;
  }
  if (ng.dot(ns) < 0.0f) ng = -ng;
  return true;
}

// Transmittance of a shadow ray towards a light `tmax` away. Opaque surfaces block it. With transmit_shadows,
// smooth dielectric interfaces let it through with (1 - F) and Beer–Lambert absorption between them (refraction
// ignored: the direct light reaching a point under water or behind glass without the caustic noise); rough
// dielectrics block it, as their own vertices sample the light. `crossed` tells whether an interface was crossed.
// For a flat pane this equals the exact transmission (1 - F)^2 of the refracted path.
inline Rgb shadow_transmittance(const Ctx& c, float eps, Vec3 o, const Vec3& d, float tmax, Media media, bool& crossed,
                                Counters& k) {
  crossed = false;
  if (!c.transmit_shadows) {
    ++k.shadow;
    return occluded(c.bvh.scene(), o, d, tmax) ? Rgb::Zero() : Rgb::Ones();
  }
  const auto& mats = c.cfg.materials;
  Rgb tr = Rgb::Ones();
  for (int segment = 0; segment < 2 * kMaxMedia; ++segment) {
    const Hit h = intersect(c.bvh.scene(), o, d, false, tmax);
    ++k.shadow;
    if (const int med = media.top(mats); med >= 0) tr *= transmittance(mats[med], h.found ? h.t : tmax);
    if (!h.found) return tr;
    const GeomData& g = c.bvh.geom(h.geom);
    if (g.kind != GeomData::Mesh) return Rgb::Zero();
    const Material& m = mats[g.material];
    if (!m.transmissive() || m.alpha() >= Bsdf::kDeltaAlpha) return Rgb::Zero();
    Vec3 ng, ns;
    const Vec3 p = o + h.t * d;
    if (surface_normals(g, h, ng, ns)) {
      const float cos_o = -d.dot(ng);
      const Crossing x = classify_dielectric(mats, media, g.material, cos_o > 0.0f);
      if (!x.pass_through) {
        // Reflectance seen from the optically thinner side at the ray's angle: a straight ray through a pane leaves
        // at the angle the refracted one would, and transmission is reciprocal, so a flat pane is exact; the ray's
        // own angle inside would meet total internal reflection no real path meets.
        const float f = fresnel_dielectric(std::abs(cos_o), std::max(x.eta, 1.0f / x.eta));
        tr *= 1.0f - f;
        crossed = true;
      }
      if (x.entering) {
        if (!media.push(g.material)) return Rgb::Zero();
      } else {
        media.remove(g.material);
      }
      o = p + ng * (cos_o > 0.0f ? -eps : eps);
    } else {
      o = p + d * eps;
    }
    tmax -= h.t;
    if (tmax <= 0.0f) return tr;
  }
  return Rgb::Zero();
}

// Everything one path (or one branch of a split path) carries between vertices.
struct PathState {
  Vec3 o, d;
  Rgb beta = Rgb::Ones();
  float eta_scale = 1.0f;
  // MIS state of the last scattering vertex. full_weight: a delta lobe (camera paths through glass, or caustics
  // on), or a path that crossed a surface NEE's shadow rays cannot cross; emitters the path finds then count
  // fully. nee_covered: caustics off and a specular reflection after a non-delta vertex; emitters are left out.
  bool full_weight = true, nee_covered = false, had_nondelta = false, camera_ray = true;  // camera_ray: counted apart
  // The ray continues a coherent beam: a camera ray, or one a delta lobe (mirror, smooth interface) turned.
  bool coherent = true;
  float prev_pdf = 0.0f;
  Vec3 prev_p;
  Media media;
  int depth = 0, passes = 0;
  std::uint32_t stream = 0;  // random stream of this branch
};

// Smooth dielectric interfaces met first split the path into its reflected and refracted branches, weighted F and
// 1 - F, instead of choosing one: at film-preview sample counts a choice leaves glass panes and dark liquids
// speckled (choosing by F starves the reflection of a dark liquid, any other choice adds variance at a clear
// pane). Later interfaces choose. Branch order and streams are fixed, so images stay deterministic.
constexpr int kMaxSplits = 4;

// Updates a path after scattering at p into world direction wi_w with sample s.
// Returns false when the path ends (media stack full, Russian roulette, zero throughput).
bool continue_path(const Ctx& c, float eps, PathState& st, const BsdfSample& s, const Vec3& p, const Vec3& ng,
                   const Vec3& wo_w, const Vec3& wi_w, int material, bool entering, CounterRng& rng) {
  const bool crosses = (wi_w.dot(ng) > 0.0f) != (wo_w.dot(ng) > 0.0f);
  st.beta *= s.weight;
  st.coherent = s.delta;
  if (!s.delta) {
    st.had_nondelta = true;
    st.nee_covered = false;
    st.full_weight = false;
    st.prev_pdf = s.pdf;
    st.prev_p = p;
  } else if (c.cfg.caustics || !st.had_nondelta) {
    st.full_weight = true;
  } else if (!(crosses && c.transmit_shadows)) {
    st.nee_covered = true;  // a reflective caustic: emitters it reaches are left out
  }
  // Caustics off and a smooth refraction after a non-delta vertex: the path stays in that vertex's MIS
  // competition with its shadow rays, which pass such interfaces in a straight line (for a flat pane the
  // directions agree exactly; for a curved surface this is the "no caustics" approximation).
  if (crosses) {
    if (entering) {
      if (!st.media.push(material)) return false;
    } else {
      st.media.remove(material);
    }
    if (s.transmitted) st.eta_scale *= s.etap * s.etap;
  }
  st.o = p + ng * (wi_w.dot(ng) > 0.0f ? eps : -eps);
  st.d = wi_w;
  ++st.depth;
  if (st.depth > c.cfg.rr_depth) {
    const float survive = std::min(1.0f, (st.beta * st.eta_scale).maxCoeff());
    if (rng.next() >= survive) return false;
    st.beta *= 1.0f / survive;
  }
  return st.beta.maxCoeff() > 0.0f && st.beta.allFinite();
}

// One camera ray's path, vertex by vertex, as a resumable state: the caller traces the ray the path asks for
// (origin(), direction()) and hands the hit to vertex(). A tile's paths then go to Embree together (trace_round
// below). `rng` is stream 0 of the (seed, pixel, sample) key; split branches draw from their own
// streams of the same key. A path's arithmetic and random numbers do not depend on which rays share its round; the
// hits can: Embree's packet kernels may round a hit differently from its single-ray kernel (one pixel of 19,200 in
// the golden "spheres" scene at 16 spp took another turn), and where two surfaces coincide (a 2D slab's water
// cavity and its air bubble) they may report the other one of a tie at equal t: a path meeting the interface
// through the other surface first draws its random numbers in another order (the bubble's frames moved by FLIP
// 0.006 at 16 and at 512 spp, against 0.014 between two seeds at 512 spp: another noise realisation, no bias seen;
// the same scene moves by 0.005 between Embree's SSE4.2 and AVX2 kernels with single rays alone). Images are
// deterministic for any thread count and tile order, not bit for bit those of single rays.
class PathLane {
public:
  void start(const Ctx& c, const Vec3& o0, const Vec3& d0, const CounterRng& rng0, std::uint64_t seed,
             std::uint64_t pixel, std::uint32_t sample) {
    PathState fresh;
    fresh.o = o0;
    fresh.d = d0;
    fresh.prev_p = o0;
    fresh.media = c.camera_media;
    st_ = fresh;
    rng_ = rng0;
    L_ = Rgb::Zero();
    n_pending_ = splits_ = 0;
    seed_ = seed;
    pixel_ = pixel;
    sample_ = sample;
  }
  const Vec3& origin() const { return st_.o; }
  const Vec3& direction() const { return st_.d; }
  const Rgb& radiance() const { return L_; }
  // The next ray continues a coherent beam: a camera ray, or one turned by at most kCoherentDepth delta lobes.
  bool coherent() const { return st_.coherent && st_.depth <= kCoherentDepth; }
  // The next waiting branch of a split path; false when the path is done.
  bool next_branch() {
    if (n_pending_ == 0) return false;
    st_ = pending_[--n_pending_].s;
    rng_ = CounterRng(seed_, pixel_, sample_, st_.stream);
    return true;
  }
  // The vertex at hit h of the ray (origin(), direction()). True: the branch goes on with a new ray; false: it ended.
  bool vertex(const Ctx& c, const Hit& h, Counters& k) {
    const auto& mats = c.cfg.materials;
    PathState& st = st_;
    CounterRng& rng = rng_;
    Rgb& L = L_;
    const std::uint64_t seed = seed_, pixel = pixel_;
    const std::uint32_t sample = sample_;
    (st.camera_ray ? k.camera : k.extension) += 1;
    st.camera_ray = false;
    if (const int med = st.media.top(mats); med >= 0) st.beta *= transmittance(mats[med], h.found ? h.t : kInf);
    if (!h.found) {
      if (c.cfg.sky.enabled && !st.nee_covered) {
        const float w = st.full_weight ? 1.0f : power_heuristic(st.prev_pdf, c.p_select * sky_pdf(st.d));
        L += st.beta * c.cfg.sky.radiance(st.d) * w;
      }
      return false;
    }
    const GeomData& g = c.bvh.geom(h.geom);
    const Vec3 p = st.o + h.t * st.d;
    if (g.kind == GeomData::Light) {
      const AreaLight& l = c.cfg.lights[g.light];
      const float cos_l = -st.d.dot(l.normal);
      if (cos_l > 0.0f && !st.nee_covered) {
        const float dist2 = (p - st.prev_p).squaredNorm();
        const float w =
            st.full_weight ? 1.0f : power_heuristic(st.prev_pdf, c.p_select * dist2 / (cos_l * l.area()));
        L += st.beta * l.radiance * w;
      }
      return false;  // emitters neither reflect nor transmit
    }
    // Offsets grow with the hit's distance from the origin (a few float ulps), so far hits on the floor do not
    // find their own surface again.
    const float eps = c.eps + 4e-7f * p.cwiseAbs().maxCoeff();
    Vec3 ng, ns;
    if (!surface_normals(g, h, ng, ns)) {  // degenerate triangle: step over it
      st.o = p + st.d * eps;
      if (++st.passes > kMaxPassThrough) return false;
      return true;
    }
    const Material& m = mats[g.material];
    const Vec3 wo_w = -st.d;
    float eta = 1.0f;
    bool entering = false;
    if (m.transmissive()) {
      const Crossing x = classify_dielectric(mats, st.media, g.material, wo_w.dot(ng) > 0.0f);
      entering = x.entering;
      if (x.pass_through) {  // no interface here: the region belongs to a medium of higher priority
        if (entering) {
          if (!st.media.push(g.material)) return false;
        } else {
          st.media.remove(g.material);
        }
        st.o = p + ng * (entering ? -eps : eps);
        if (!c.transmit_shadows) st.full_weight = true;  // shadow rays stop at every dielectric surface
        if (++st.passes > kMaxPassThrough) return false;
        return true;
      }
      eta = x.eta;
      if ((wo_w.dot(ns) > 0.0f) != (wo_w.dot(ng) > 0.0f)) ns = ng;
    } else {
      if (wo_w.dot(ng) < 0.0f) {
        ng = -ng;
        ns = -ns;
      }
      if (wo_w.dot(ns) <= 0.0f) ns = ng;
    }
    if (st.depth >= c.cfg.max_depth) return false;

    const Bsdf bsdf = Bsdf::make(m, m.albedo_at(p), eta, wo_w.dot(ns));
    // Follows the path into world direction wi_w; false ends the branch.
    auto follow = [&](PathState& path, const BsdfSample& s, const Vec3& wi_w, CounterRng& r) {
      if (!m.transmissive() && (wi_w.dot(ng) > 0.0f) != (wo_w.dot(ng) > 0.0f))
        return false;  // a shading-normal lobe reaching under the geometric surface
      return continue_path(c, eps, path, s, p, ng, wo_w, wi_w, g.material, entering, r);
    };

    if (bsdf.is_delta()) {
      // Mirrors and smooth interfaces: directions reflected and refracted about ns in world coordinates (no
      // tangent frame), and no light sampling.
      BsdfSample refl, trans;
      if (m.transmissive() && splits_ < kMaxSplits && n_pending_ < kMaxSplits && bsdf.split(wo_w, ns, refl, trans)) {
        PathState& branch = *new (&pending_[n_pending_].s) PathState(st);
        branch.stream = static_cast<std::uint32_t>(++splits_);
        CounterRng branch_rng(seed, pixel, sample, branch.stream);
        if (follow(branch, refl, unit_near(refl.wi), branch_rng)) ++n_pending_;
        if (!follow(st, trans, unit_near(trans.wi), rng)) return false;
        return true;
      }
      const float uc = rng.next();
      rng.skip(2);  // the two a glossy lobe draws for its direction: vertices consume the stream alike
      BsdfSample s;
      if (!bsdf.sample_delta(wo_w, ns, uc, s) || !follow(st, s, unit_near(s.wi), rng)) return false;
      return true;
    }

    Vec3 t, b;
    orthonormal_basis(ns, t, b);
    const Vec3 wo(wo_w.dot(t), wo_w.dot(b), wo_w.dot(ns));
    if (c.n_lights > 0) {
      const float us = rng.next(), u1 = rng.next(), u2 = rng.next();
      LightSample ls;
      if (sample_light(c, p, us, u1, u2, ls)) {
        const Vec3 wi(ls.wi.dot(t), ls.wi.dot(b), ls.wi.dot(ns));
        const bool above = ls.wi.dot(ng) > 0.0f;
        float pdf_bsdf = 0.0f;
        const Rgb f = bsdf.eval(wo, wi, pdf_bsdf) * std::abs(wi.z());
        if ((m.transmissive() || above) && f.maxCoeff() > 0.0f) {
          // The shadow ray starts in the medium on its side of this surface.
          Media shadow_media = st.media;
          if (m.transmissive() && above != (wo_w.dot(ng) > 0.0f)) {
            if (entering) shadow_media.push(g.material); else shadow_media.remove(g.material);
          }
          const Vec3 so = p + ng * (above ? eps : -eps);
          const float tmax = std::isinf(ls.dist) ? kInf : ls.dist * (1.0f - 1e-4f) - eps;
          bool crossed = false;
          const Rgb tr = shadow_transmittance(c, eps, so, ls.wi, tmax, shadow_media, crossed, k);
          if (tr.maxCoeff() > 0.0f) {
            const float w = power_heuristic(ls.pdf, pdf_bsdf);
            L += st.beta * f * tr * ls.radiance * (w / ls.pdf);
          }
        }
      }
    }
    const float uc = rng.next(), u1 = rng.next(), u2 = rng.next();
    BsdfSample s;
    if (!bsdf.sample(wo, uc, u1, u2, s)) return false;
    if (!follow(st, s, unit_near(s.wi.x() * t + s.wi.y() * b + s.wi.z() * ns), rng)) return false;
    return true;
  }

private:
  // Branches waiting their turn, constructed only when a path splits (most never do).
  union Slot {
    Slot() {}
    PathState s;
  } pending_[kMaxSplits];
  PathState st_;
  CounterRng rng_{0, 0, 0};
  Rgb L_ = Rgb::Zero();
  int n_pending_ = 0, splits_ = 0;
  std::uint64_t seed_ = 0, pixel_ = 0;
  std::uint32_t sample_ = 0;
};

// One round of a tile's paths: traces the ray of each of the m live paths live[0..m), hands each path its hit, and
// compacts live[] to the paths that go on; returns their number. The rays go to Embree as two streams
// (rtcIntersect1M): those that continue a coherent beam (PathLane::coherent) as a coherent stream, which Embree
// sorts by direction octant and traces in packets, the rest as an incoherent stream (traced one by one).
// Measured in one process, renders alternating, against every ray in the incoherent stream (whose bubble frame
// matched single rays' to FLIP 1e-5 at 512 spp): bench_render's 100k-triangle ball (1280 x 720, 1 spp,
// 4 alternations) 1.30x water, 1.07x tissue, 1.10x metal; the bubble's frames 10-12 (the main job's scene and
// size, 5 alternations) 0.99x. Coherent for every ray a delta lobe turned: the ball 1.45 / 1.09 / 1.10x but the
// bubble 0.84x (deep in its glass and liquid the beams have spread, and packets of spread rays cost more than
// single ones); camera rays and one delta bounce: ball water 1.21x, bubble 1.01x.
int trace_round(const Ctx& c, PathLane* paths, int* live, int m, RTCRayHit* rays, Counters& k) {
  int a = 0;  // coherent rays first, in tile order
  for (int r = 0; r < m; ++r)
    if (paths[live[r]].coherent()) std::swap(live[a++], live[r]);
  for (int r = 0; r < m; ++r) set_ray(rays[r], paths[live[r]].origin(), paths[live[r]].direction());
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  const RTCScene scene = c.bvh.scene();
  if (a > 0) {
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    rtcIntersect1M(scene, &ctx, rays, static_cast<unsigned>(a), sizeof(RTCRayHit));
  }
  if (m > a) {
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
    rtcIntersect1M(scene, &ctx, rays + a, static_cast<unsigned>(m - a), sizeof(RTCRayHit));
  }
  int n_live = 0;
  for (int r = 0; r < m; ++r) {
    PathLane& path = paths[live[r]];
    if (path.vertex(c, hit_of(rays[r]), k) || path.next_branch()) live[n_live++] = live[r];
  }
  return n_live;
}

struct CameraFrame {
  Vec3 position, forward, right, up;
  float sx, sy;  // image-plane half extents at unit distance
  int width, height;
  explicit CameraFrame(const Camera& cam) : position(cam.position), width(cam.width), height(cam.height) {
    cam.basis(forward, right, up);
    sy = static_cast<float>(std::tan(0.5 * cam.fov_y_deg * 3.14159265358979323846 / 180.0));
    sx = sy * static_cast<float>(cam.width) / static_cast<float>(cam.height);
  }
  Vec3 dir(float px, float py) const {
    const float a = (2.0f * px / static_cast<float>(width) - 1.0f) * sx;
    const float b = (1.0f - 2.0f * py / static_cast<float>(height)) * sy;
    return unit(forward + a * right + b * up);
  }
};

template <class PerPixel>
void for_each_tile(int width, int height, PerPixel&& fn) {
  const int tx = (width + kTile - 1) / kTile, ty = (height + kTile - 1) / kTile;
  tbb::parallel_for(tbb::blocked_range<int>(0, tx * ty, 1), [&](const tbb::blocked_range<int>& r) {
    DenormalsOff ftz;
    for (int tile = r.begin(); tile != r.end(); ++tile) {
      const int x0 = (tile % tx) * kTile, y0 = (tile / tx) * kTile;
      fn(x0, y0, std::min(x0 + kTile, width), std::min(y0 + kTile, height));
    }
  });
}

}  // namespace

struct PathTracer::Impl {
  EmbreeDevice device;
  explicit Impl(const EmbreeOptions& o) : device(o.threads, o.isa) {}
};

PathTracer::PathTracer(const EmbreeOptions& options) : impl_(std::make_unique<Impl>(options)) {}
PathTracer::~PathTracer() = default;

Image PathTracer::render(const RenderConfig& cfg, const FrameScene& scene, TraceStats* stats,
                         std::vector<std::string>* warnings) {
  DenormalsOff ftz;
  const SceneBvh bvh(impl_->device, scene, cfg, true);
  Ctx c{cfg, bvh, {}, 0, 0.0f, bvh.epsilon()};
  for (int m : camera_media(bvh, scene, cfg, warnings)) c.camera_media.push(m);
  c.n_lights = static_cast<int>(cfg.lights.size()) + (cfg.sky.enabled ? 1 : 0);
  if (!cfg.caustics)
    for (const auto& sm : scene.meshes) {
      const Material& m = cfg.materials[sm.material];
      if (m.transmissive() && m.alpha() < Bsdf::kDeltaAlpha) c.transmit_shadows = true;
    }
  c.p_select = c.n_lights > 0 ? 1.0f / static_cast<float>(c.n_lights) : 0.0f;

  const CameraFrame cam(cfg.camera);
  Image img(cfg.camera.width, cfg.camera.height);
  std::atomic<std::uint64_t> n_camera{0}, n_ext{0}, n_shadow{0}, n_dropped{0};
  const auto t0 = std::chrono::steady_clock::now();
  const float inv_spp = 1.0f / static_cast<float>(cfg.spp);
  for_each_tile(img.width, img.height, [&](int x0, int y0, int x1, int y1) {
    Counters k;
    Rgb sum[kTile * kTile];
    for (Rgb& v : sum) v = Rgb::Zero();
    // Sample by sample, the tile's paths advance together, a vertex per round: each round traces the ray every live
    // path asks for (trace_round). Each pixel still sums its samples in order 0, 1, ...
    const int w = x1 - x0, n = w * (y1 - y0);
    const std::unique_ptr<PathLane[]> paths(new PathLane[n]);
    const std::unique_ptr<RTCRayHit[]> rays(new RTCRayHit[n]);
    const std::unique_ptr<int[]> live(new int[n]);
    for (int s = 0; s < cfg.spp; ++s) {
      for (int i = 0; i < n; ++i) {
        const int x = x0 + i % w, y = y0 + i / w;
        const std::uint64_t pixel = static_cast<std::uint64_t>(y) * img.width + x;
        CounterRng rng(cfg.seed, pixel, static_cast<std::uint32_t>(s));
        const float jx = rng.next(), jy = rng.next();
        paths[i].start(c, cam.position, cam.dir(static_cast<float>(x) + jx, static_cast<float>(y) + jy), rng,
                       cfg.seed, pixel, static_cast<std::uint32_t>(s));
        live[i] = i;
      }
      for (int m = n; m > 0;) m = trace_round(c, paths.get(), live.get(), m, rays.get(), k);
      for (int i = 0; i < n; ++i) {
        Rgb l = paths[i].radiance();
        if (!l.allFinite()) {
          ++k.dropped;
          continue;
        }
        if (cfg.max_radiance > 0.0f) {
          const float mx = l.maxCoeff();
          if (mx > cfg.max_radiance) l *= cfg.max_radiance / mx;
        }
        sum[(i / w) * kTile + (i % w)] += l;
      }
    }
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) {
        float* px = img.at(x, y);
        const Rgb& v = sum[(y - y0) * kTile + (x - x0)];
        for (int ch = 0; ch < 3; ++ch) px[ch] = v[ch] * inv_spp;
      }
    n_camera += k.camera;
    n_ext += k.extension;
    n_shadow += k.shadow;
    n_dropped += k.dropped;
  });
  if (stats) {
    stats->camera_rays = n_camera;
    stats->extension_rays = n_ext;
    stats->shadow_rays = n_shadow;
    stats->dropped_samples = n_dropped;
    stats->build_seconds = bvh.build_seconds();
    stats->trace_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return img;
}

TraceStats PathTracer::raw_primary_rays(const RenderConfig& cfg, const FrameScene& scene, int passes) {
  DenormalsOff ftz;
  const SceneBvh bvh(impl_->device, scene, cfg, true);
  const CameraFrame cam(cfg.camera);
  std::atomic<std::uint64_t> n{0}, n_hits{0};
  const auto t0 = std::chrono::steady_clock::now();
  for (int pass = 0; pass < passes; ++pass)
    for_each_tile(cfg.camera.width, cfg.camera.height, [&](int x0, int y0, int x1, int y1) {
      std::uint64_t hits = 0;
      for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x)
          hits += intersect(bvh.scene(), cam.position, cam.dir(x + 0.5f, y + 0.5f), true).found ? 1 : 0;
      n += static_cast<std::uint64_t>(x1 - x0) * (y1 - y0);
      n_hits += hits;
    });
  TraceStats s;
  s.camera_rays = n;
  s.primary_hits = n_hits;
  s.build_seconds = bvh.build_seconds();
  s.trace_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

}  // namespace mpsfx::render
