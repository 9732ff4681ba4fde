#include "render/gl_renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

// OSMesa exports every GL entry point itself; never link libGL (DEPENDENCIES.md, trap 5).
#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>
#include <GL/gl.h>
#include <GL/glext.h>

#include <fmt/format.h>

#include "render/embree_scene.h"

namespace mpsfx::render {

namespace {

constexpr int kMaxGlLights = 8;

const char* kSurfaceVs = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_nrm;
uniform mat4 u_viewproj;
out vec3 v_pos;
out vec3 v_nrm;
void main() {
  v_pos = a_pos;
  v_nrm = a_nrm;
  gl_Position = u_viewproj * vec4(a_pos, 1.0);
}
)";

// Shared lighting code: the sky function is the path tracer's (Sky::radiance).
const char* kCommonFs = R"(
uniform vec3 u_eye;
uniform int u_sky;
uniform vec3 u_zenith, u_horizon, u_ground;
uniform int u_nlights;
uniform vec3 u_lpos[8], u_lnrm[8], u_lpower[8];
uniform float u_lsize[8];
const float PI = 3.14159265358979;
vec3 sky(vec3 d) {
  if (u_sky == 0) return vec3(0.0);
  return d.y < 0.0 ? u_ground : u_horizon + (u_zenith - u_horizon) * d.y;
}
// Cosine-weighted mean of the sky over the hemisphere about n (exact for n = +y and n = -y, blended between).
vec3 sky_mean(vec3 n) {
  if (u_sky == 0) return vec3(0.0);
  vec3 up = u_horizon + (u_zenith - u_horizon) * (2.0 / 3.0);
  return mix(u_ground, up, 0.5 + 0.5 * n.y);
}
float fresnel_dielectric(float ci, float eta) {
  ci = clamp(ci, -1.0, 1.0);
  if (ci < 0.0) { eta = 1.0 / eta; ci = -ci; }
  float s2 = (1.0 - ci * ci) / (eta * eta);
  if (s2 >= 1.0) return 1.0;
  float ct = sqrt(1.0 - s2);
  float rp = (eta * ci - ct) / (eta * ci + ct), rs = (ci - eta * ct) / (ci + eta * ct);
  return 0.5 * (rp * rp + rs * rs);
}
float ggx_d(float nh, float a) {
  float a2 = a * a, d = nh * nh * (a2 - 1.0) + 1.0;
  return a2 / (PI * d * d);
}
float smith_vis(float nl, float nv, float a) {  // G / (4 nl nv), height-correlated
  float a2 = a * a;
  float gv = nl * sqrt(nv * nv * (1.0 - a2) + a2), gl = nv * sqrt(nl * nl * (1.0 - a2) + a2);
  return 0.5 / max(gv + gl, 1e-6);
}
// Irradiance of the area lights (each as a point at its centre with the emitter's cosine).
void diffuse_lights(vec3 p, vec3 n, out vec3 irr) {
  irr = vec3(0.0);
  for (int i = 0; i < u_nlights; ++i) {
    vec3 l = u_lpos[i] - p;
    float d2 = max(dot(l, l), 1e-8);
    l *= inversesqrt(d2);
    irr += u_lpower[i] * (max(dot(-l, u_lnrm[i]), 0.0) * max(dot(n, l), 0.0) / d2);
  }
}
// Direct light of the area lights (each as a point at its centre, highlight widened by its angular size):
// irradiance for the diffuse part and the GGX specular radiance with Fresnel from f0 (or the dielectric index).
void area_lights(vec3 p, vec3 n, vec3 v, float alpha, vec3 f0, float ior, out vec3 irr, out vec3 spec) {
  irr = vec3(0.0);
  spec = vec3(0.0);
  float nv = max(dot(n, v), 1e-4);
  for (int i = 0; i < u_nlights; ++i) {
    vec3 l = u_lpos[i] - p;
    float d2 = max(dot(l, l), 1e-8);
    l *= inversesqrt(d2);
    float ce = max(dot(-l, u_lnrm[i]), 0.0), nl = max(dot(n, l), 0.0);
    vec3 e = u_lpower[i] * ce * nl / d2;
    irr += e;
    float a = clamp(alpha + 0.5 * u_lsize[i] * inversesqrt(d2), 0.02, 1.0);
    vec3 h = normalize(l + v);
    float vh = max(dot(v, h), 0.0);
    float m = 1.0 - vh, m2 = m * m;
    vec3 f = ior > 0.0 ? vec3(fresnel_dielectric(vh, ior)) : f0 + (1.0 - f0) * (m2 * m2 * m);
    spec += e * f * ggx_d(max(dot(n, h), 0.0), a) * smith_vis(nl, nv, a);
  }
}
)";

const char* kSurfaceFsMain = R"(
in vec3 v_pos;
in vec3 v_nrm;
out vec4 o_color;
uniform vec3 u_color, u_color2, u_f0, u_absorb;
uniform float u_checker, u_ior, u_alpha;
uniform sampler2D u_back_depth;
uniform sampler2D u_background;
uniform mat4 u_viewproj_fs;
uniform vec2 u_inv_size;
uniform float u_near, u_far;
const float DEPTH_RANGE = 0.9999;  // surfaces use [0, DEPTH_RANGE]; 1 is the sky's
float eye_depth(float d) {
  float z = 2.0 * d / DEPTH_RANGE - 1.0;
  return 2.0 * u_near * u_far / (u_far + u_near - z * (u_far - u_near));
}
void main() {
  vec3 n = normalize(v_nrm);
  vec3 v = normalize(u_eye - v_pos);
#if MATERIAL_TYPE == 3
  // Front faces only reach here (back faces are culled): n faces the viewer.
  float f = fresnel_dielectric(dot(n, v), u_ior);
  vec3 irr, spec;
  area_lights(v_pos, n, v, u_alpha, vec3(0.0), u_ior, irr, spec);
  vec2 uv = gl_FragCoord.xy * u_inv_size;
  float thickness = clamp(eye_depth(texture(u_back_depth, uv).r) - eye_depth(gl_FragCoord.z), 0.0, 1e3);
  // Screen-space refraction: the background where the refracted ray leaves the volume, approximately.
  vec3 rd = refract(-v, n, 1.0 / u_ior);
  vec4 q = u_viewproj_fs * vec4(v_pos + rd * thickness, 1.0);
  vec2 quv = clamp(0.5 * q.xy / max(q.w, 1e-6) + 0.5, vec2(0.0), vec2(1.0));
  vec3 behind = texture(u_background, q.w > 0.0 ? quv : uv).rgb;
  o_color = vec4(f * sky(reflect(-v, n)) + spec + (1.0 - f) * exp(-u_absorb * thickness) * behind, 1.0);
#else
  if (dot(n, v) < 0.0) n = -n;  // opaque surfaces are two-sided
  vec3 albedo = u_color;
  if (u_checker > 0.0) {
    // The checkerboard fades to its mean colour where a pixel covers many squares (no moire in the distance).
    vec3 q = v_pos / u_checker;
    vec3 c = floor(q);
    albedo = mod(c.x + c.y + c.z, 2.0) > 0.5 ? u_color2 : u_color;
    vec3 w = fwidth(q);
    albedo = mix(albedo, 0.5 * (u_color + u_color2), smoothstep(0.25, 1.0, max(w.x, max(w.y, w.z))));
  }
  vec3 irr, spec;
  vec3 r = reflect(-v, n);
#if MATERIAL_TYPE == 2
  area_lights(v_pos, n, v, u_alpha, u_f0, 0.0, irr, spec);
  float m = 1.0 - max(dot(n, v), 0.0), m2 = m * m;
  vec3 f = u_f0 + (1.0 - u_f0) * (m2 * m2 * m);
  o_color = vec4(spec + f * mix(sky(r), sky_mean(n), u_alpha), 1.0);
#elif MATERIAL_TYPE == 1
  area_lights(v_pos, n, v, u_alpha, vec3(0.0), u_ior, irr, spec);
  float f = fresnel_dielectric(max(dot(n, v), 0.0), u_ior);
  float f0 = (u_ior - 1.0) / (u_ior + 1.0);
  vec3 diffuse = albedo * (1.0 - f0 * f0) * (irr / PI + sky_mean(n));
  o_color = vec4(diffuse + spec + f * mix(sky(r), sky_mean(n), sqrt(u_alpha)), 1.0);
#else
  diffuse_lights(v_pos, n, irr);
  o_color = vec4(albedo * (irr / PI + sky_mean(n)), 1.0);
#endif
#endif
}
)";

const char* kSkyVs = R"(#version 330 core
out vec2 v_ndc;
void main() {
  vec2 p = vec2(gl_VertexID == 1 ? 3.0 : -1.0, gl_VertexID == 2 ? 3.0 : -1.0);
  v_ndc = p;
  gl_Position = vec4(p, 1.0, 1.0);  // at the far plane: depth 1
}
)";

const char* kSkyFsMain = R"(
in vec2 v_ndc;
out vec4 o_color;
uniform mat4 u_inv_viewproj;
void main() {
  vec4 w = u_inv_viewproj * vec4(v_ndc, 1.0, 1.0);
  o_color = vec4(sky(normalize(w.xyz / w.w - u_eye)), 1.0);
}
)";

const char* kDepthFs = R"(#version 330 core
void main() {}
)";

GLuint compile(GLenum type, const std::string& src) {
  const GLuint s = glCreateShader(type);
  const char* p = src.c_str();
  glShaderSource(s, 1, &p, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("OpenGL shader does not compile: ") + log);
  }
  return s;
}

GLuint link(const std::string& vs, const std::string& fs) {
  const GLuint p = glCreateProgram();
  const GLuint a = compile(GL_VERTEX_SHADER, vs), b = compile(GL_FRAGMENT_SHADER, fs);
  glAttachShader(p, a);
  glAttachShader(p, b);
  glLinkProgram(p);
  glDeleteShader(a);
  glDeleteShader(b);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetProgramInfoLog(p, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("OpenGL program does not link: ") + log);
  }
  return p;
}

struct GpuMesh {
  GLuint vao = 0, vbo = 0, ebo = 0;
  GLsizei count = 0;
  int material = -1;
  float view_distance = 0.0f;  // of the bounding-box centre, for back-to-front order of transparent meshes
  bool floor = false;          // drawn with depth clamping: it reaches far beyond the depth range
};

void upload(GpuMesh& g, const TriMesh& m) {
  std::vector<float> interleaved(m.positions.size() * 6);
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    std::memcpy(&interleaved[6 * i], m.positions[i].data(), 12);
    std::memcpy(&interleaved[6 * i + 3], m.normals[i].data(), 12);
  }
  glGenVertexArrays(1, &g.vao);
  glBindVertexArray(g.vao);
  glGenBuffers(1, &g.vbo);
  glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(interleaved.size() * sizeof(float)), interleaved.data(),
               GL_STATIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 24, nullptr);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 24, reinterpret_cast<void*>(12));
  glGenBuffers(1, &g.ebo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.ebo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(m.triangles.size() * 12), m.triangles.data(),
               GL_STATIC_DRAW);
  g.count = static_cast<GLsizei>(m.triangles.size() * 3);
  glBindVertexArray(0);
}

void release(GpuMesh& g) {
  glDeleteBuffers(1, &g.vbo);
  glDeleteBuffers(1, &g.ebo);
  glDeleteVertexArrays(1, &g.vao);
  g = GpuMesh{};
}

}  // namespace

struct GlRenderer::Impl {
  OSMesaContext ctx = nullptr;
  std::vector<unsigned char> dummy;  // OSMesa's own (unused) colour buffer; we draw into framebuffer objects
  // One program per material type: llvmpipe runs every branch of a shader under execution masks, so an
  // uber-shader costs the sum of all material paths per fragment (ten times the plain draw here).
  GLuint surface[4] = {0, 0, 0, 0}, sky = 0, depth_only = 0, empty_vao = 0;
  int fbo_w = 0, fbo_h = 0, fbo_samples = 0;
  GLuint ms_fbo = 0, ms_color = 0, ms_depth = 0;       // the scene (multisampled when samples > 1)
  GLuint out_fbo = 0, out_color = 0;                   // single-sample resolve target read back
  GLuint back_fbo = 0, back_depth = 0;                 // nearest back face or opaque surface, as a texture
  GLuint bg_fbo = 0, bg_color = 0;                     // what lies behind a transparent mesh, as a texture
  std::unique_ptr<EmbreeDevice> embree;                // for the camera-inside-geometry check

  Impl() {
    const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION, 3, OSMESA_CONTEXT_MINOR_VERSION, 3, 0};
    ctx = OSMesaCreateContextAttribs(attribs, nullptr);
    if (!ctx) throw std::runtime_error("OSMesa: cannot create an OpenGL 3.3 core context");
    dummy.assign(16 * 16 * 4, 0);
    make_current();
    const std::string header = "#version 330 core\n";
    for (int t = 0; t < 4; ++t)
      surface[t] = link(kSurfaceVs, header + "#define MATERIAL_TYPE " + std::to_string(t) + "\n" + kCommonFs + kSurfaceFsMain);
    sky = link(kSkyVs, header + kCommonFs + kSkyFsMain);
    depth_only = link(kSurfaceVs, kDepthFs);
    glGenVertexArrays(1, &empty_vao);
  }

  ~Impl() {
    if (!ctx) return;
    make_current();
    free_targets();
    for (GLuint p : surface) glDeleteProgram(p);
    glDeleteProgram(sky);
    glDeleteProgram(depth_only);
    glDeleteVertexArrays(1, &empty_vao);
    OSMesaDestroyContext(ctx);
  }

  void make_current() {
    if (!OSMesaMakeCurrent(ctx, dummy.data(), GL_UNSIGNED_BYTE, 16, 16))
      throw std::runtime_error("OSMesa: cannot make the context current");
  }

  void free_targets() {
    glDeleteFramebuffers(1, &ms_fbo);
    glDeleteFramebuffers(1, &out_fbo);
    glDeleteFramebuffers(1, &back_fbo);
    glDeleteFramebuffers(1, &bg_fbo);
    glDeleteTextures(1, &bg_color);
    glDeleteRenderbuffers(1, &ms_color);
    glDeleteRenderbuffers(1, &ms_depth);
    glDeleteRenderbuffers(1, &out_color);
    glDeleteTextures(1, &back_depth);
    ms_fbo = out_fbo = back_fbo = bg_fbo = ms_color = ms_depth = out_color = back_depth = bg_color = 0;
  }

  void ensure_targets(int w, int h, int samples) {
    if (w == fbo_w && h == fbo_h && samples == fbo_samples) return;
    free_targets();
    GLint max_samples = 1;
    glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
    samples = std::min(samples, static_cast<int>(max_samples));
    auto check = [](const char* what) {
      if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
        throw std::runtime_error(std::string("OpenGL: incomplete framebuffer (") + what + ")");
    };
    glGenRenderbuffers(1, &ms_color);
    glBindRenderbuffer(GL_RENDERBUFFER, ms_color);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples > 1 ? samples : 0, GL_SRGB8_ALPHA8, w, h);
    glGenRenderbuffers(1, &ms_depth);
    glBindRenderbuffer(GL_RENDERBUFFER, ms_depth);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples > 1 ? samples : 0, GL_DEPTH_COMPONENT24, w, h);
    glGenFramebuffers(1, &ms_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, ms_fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, ms_color);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, ms_depth);
    check("scene");

    glGenRenderbuffers(1, &out_color);
    glBindRenderbuffer(GL_RENDERBUFFER, out_color);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_SRGB8_ALPHA8, w, h);
    auto depth_texture = [&](GLuint& tex) {
      glGenTextures(1, &tex);
      glBindTexture(GL_TEXTURE_2D, tex);
      glTexImage2D(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT24, w, h, 0, GL_DEPTH_COMPONENT, GL_UNSIGNED_INT, nullptr);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    };
    glGenFramebuffers(1, &out_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, out_fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, out_color);
    check("resolve");

    glGenTextures(1, &bg_color);
    glBindTexture(GL_TEXTURE_2D, bg_color);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_SRGB8_ALPHA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glGenFramebuffers(1, &bg_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, bg_fbo);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, bg_color, 0);
    check("background");

    depth_texture(back_depth);
    glGenFramebuffers(1, &back_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, back_fbo);
    glDrawBuffer(GL_NONE);
    glReadBuffer(GL_NONE);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, back_depth, 0);
    check("back depth");
    fbo_w = w;
    fbo_h = h;
    fbo_samples = samples;
  }

  void set_frame_uniforms(GLuint prog, const RenderConfig& cfg) {
    glUseProgram(prog);
    glUniform3fv(glGetUniformLocation(prog, "u_eye"), 1, cfg.camera.position.data());
    glUniform1i(glGetUniformLocation(prog, "u_sky"), cfg.sky.enabled ? 1 : 0);
    glUniform3fv(glGetUniformLocation(prog, "u_zenith"), 1, cfg.sky.zenith.data());
    glUniform3fv(glGetUniformLocation(prog, "u_horizon"), 1, cfg.sky.horizon.data());
    glUniform3fv(glGetUniformLocation(prog, "u_ground"), 1, cfg.sky.ground.data());
    const int n = std::min<int>(kMaxGlLights, static_cast<int>(cfg.lights.size()));
    glUniform1i(glGetUniformLocation(prog, "u_nlights"), n);
    for (int i = 0; i < n; ++i) {
      const AreaLight& l = cfg.lights[i];
      const Rgb power = l.radiance * l.area();
      glUniform3fv(glGetUniformLocation(prog, fmt::format("u_lpos[{}]", i).c_str()), 1, l.center.data());
      glUniform3fv(glGetUniformLocation(prog, fmt::format("u_lnrm[{}]", i).c_str()), 1, l.normal.data());
      glUniform3fv(glGetUniformLocation(prog, fmt::format("u_lpower[{}]", i).c_str()), 1, power.data());
      glUniform1f(glGetUniformLocation(prog, fmt::format("u_lsize[{}]", i).c_str()),
                  std::sqrt(l.width * l.width + l.height * l.height));
    }
  }

  static int type_index(const Material& m) {
    switch (m.type) {
      case MaterialType::Diffuse: return 0;
      case MaterialType::Plastic: return 1;
      case MaterialType::Conductor: return 2;
      case MaterialType::Dielectric: return 3;
    }
    return 0;
  }

  // Binds the material's program and sets its uniforms.
  GLuint use_material(const Material& m) {
    const GLuint p = surface[type_index(m)];
    glUseProgram(p);
    glUniform3fv(glGetUniformLocation(p, "u_color"), 1, m.color.data());
    glUniform3fv(glGetUniformLocation(p, "u_color2"), 1, m.checker_color.data());
    glUniform1f(glGetUniformLocation(p, "u_checker"), m.checker_size);
    const Rgb f0 = m.preview_color();
    glUniform3fv(glGetUniformLocation(p, "u_f0"), 1, f0.data());
    glUniform3fv(glGetUniformLocation(p, "u_absorb"), 1, m.absorption.data());
    glUniform1f(glGetUniformLocation(p, "u_ior"), m.ior);
    glUniform1f(glGetUniformLocation(p, "u_alpha"), m.alpha());
    return p;
  }

  std::vector<std::uint8_t> draw(const RenderConfig& cfg, const std::vector<GpuMesh>& meshes, float near_plane,
                                 float far_plane) {
    const int w = cfg.camera.width, h = cfg.camera.height;
    ensure_targets(w, h, cfg.gl_samples);
    const Eigen::Matrix4f vp = cfg.camera.projection_matrix(near_plane, far_plane) * cfg.camera.view_matrix();
    const Eigen::Matrix4f inv_vp = vp.inverse();
    glViewport(0, 0, w, h);

    // 1. Opaque surfaces, then the sky where nothing was drawn, into the scene framebuffer (linear light,
    // sRGB-encoded on store).
    glBindFramebuffer(GL_FRAMEBUFFER, ms_fbo);
    glEnable(GL_FRAMEBUFFER_SRGB);
    glDepthMask(GL_TRUE);
    glClearDepth(1.0);
    glClear(GL_DEPTH_BUFFER_BIT);
    // Surfaces keep depth 1 free for the sky (DEPTH_RANGE in the shader).
    glDepthRange(0.0, 0.9999);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_CULL_FACE);
    for (GLuint p : surface) {
      set_frame_uniforms(p, cfg);
      glUniformMatrix4fv(glGetUniformLocation(p, "u_viewproj"), 1, GL_FALSE, vp.data());
    }
    std::vector<const GpuMesh*> transparent;
    for (const GpuMesh& g : meshes) {
      const Material& m = cfg.materials[g.material];
      if (m.transmissive()) {
        transparent.push_back(&g);
        continue;
      }
      use_material(m);
      if (g.floor) glEnable(GL_DEPTH_CLAMP);
      glBindVertexArray(g.vao);
      glDrawElements(GL_TRIANGLES, g.count, GL_UNSIGNED_INT, nullptr);
      if (g.floor) glDisable(GL_DEPTH_CLAMP);
    }

    // The sky: a full-screen triangle at the far plane, shaded only where the depth buffer is still clear.
    glDepthFunc(GL_LEQUAL);
    glDepthMask(GL_FALSE);
    glDepthRange(0.0, 1.0);
    set_frame_uniforms(sky, cfg);
    glUniformMatrix4fv(glGetUniformLocation(sky, "u_inv_viewproj"), 1, GL_FALSE, inv_vp.data());
    glBindVertexArray(empty_vao);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_TRUE);
    glDepthRange(0.0, 0.9999);
    if (!transparent.empty()) {
      // Liquids and glass, back to front. Per mesh: 2. what lies behind it (resolved colour) and its thickness
      // reference (the nearest of its back faces over the opaque depth); 3. its front faces, replacing the colour
      // by F x reflection + (1 - F) x exp(-sigma d) x the background along the refracted ray.
      std::sort(transparent.begin(), transparent.end(),
                [](const GpuMesh* a, const GpuMesh* b) { return a->view_distance > b->view_distance; });
      glEnable(GL_CULL_FACE);
      glUseProgram(depth_only);
      glUniformMatrix4fv(glGetUniformLocation(depth_only, "u_viewproj"), 1, GL_FALSE, vp.data());
      const GLuint glass = surface[3];
      glUseProgram(glass);
      glActiveTexture(GL_TEXTURE0);
      glBindTexture(GL_TEXTURE_2D, back_depth);
      glActiveTexture(GL_TEXTURE1);
      glBindTexture(GL_TEXTURE_2D, bg_color);
      glUniform1i(glGetUniformLocation(glass, "u_back_depth"), 0);
      glUniform1i(glGetUniformLocation(glass, "u_background"), 1);
      glUniformMatrix4fv(glGetUniformLocation(glass, "u_viewproj_fs"), 1, GL_FALSE, vp.data());
      glUniform2f(glGetUniformLocation(glass, "u_inv_size"), 1.0f / static_cast<float>(w), 1.0f / static_cast<float>(h));
      glUniform1f(glGetUniformLocation(glass, "u_near"), near_plane);
      glUniform1f(glGetUniformLocation(glass, "u_far"), far_plane);
      for (const GpuMesh* g : transparent) {
        glBindFramebuffer(GL_READ_FRAMEBUFFER, ms_fbo);
        glBindFramebuffer(GL_DRAW_FRAMEBUFFER, bg_fbo);
        glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL_COLOR_BUFFER_BIT, GL_NEAREST);
        glBindFramebuffer(GL_DRAW_FRAMEBUFFER, back_fbo);
        glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL_DEPTH_BUFFER_BIT, GL_NEAREST);
        glBindFramebuffer(GL_FRAMEBUFFER, back_fbo);
        glDepthMask(GL_TRUE);
        glCullFace(GL_FRONT);
        glUseProgram(depth_only);
        glBindVertexArray(g->vao);
        glDrawElements(GL_TRIANGLES, g->count, GL_UNSIGNED_INT, nullptr);

        glBindFramebuffer(GL_FRAMEBUFFER, ms_fbo);
        glDepthMask(GL_FALSE);
        glCullFace(GL_BACK);
        use_material(cfg.materials[g->material]);
        glDrawElements(GL_TRIANGLES, g->count, GL_UNSIGNED_INT, nullptr);
      }
      glActiveTexture(GL_TEXTURE0);
      glDisable(GL_CULL_FACE);
      glDepthMask(GL_TRUE);
    }

    // 4. Resolve and read back (OpenGL rows run bottom-up).
    glBindFramebuffer(GL_READ_FRAMEBUFFER, ms_fbo);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, out_fbo);
    glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, out_fbo);
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    std::vector<std::uint8_t> rgba(static_cast<std::size_t>(w) * h * 4);
    glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
    glBindVertexArray(0);
    if (const GLenum err = glGetError(); err != GL_NO_ERROR)
      throw std::runtime_error(fmt::format("OpenGL error 0x{:x} while drawing", err));
    std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w) * h * 3);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 0; c < 3; ++c)
          rgb[(static_cast<std::size_t>(y) * w + x) * 3 + c] = rgba[(static_cast<std::size_t>(h - 1 - y) * w + x) * 4 + c];
    return rgb;
  }
};

GlRenderer::GlRenderer() : impl_(std::make_unique<Impl>()) {}
GlRenderer::~GlRenderer() = default;

std::string GlRenderer::renderer_string() const {
  impl_->make_current();
  const auto* s = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  return s ? s : "unknown";
}

Image GlRenderer::render(const RenderConfig& cfg, const FrameScene& scene, GlStats* stats,
                         std::vector<std::string>* warnings) {
  return render_repeated(cfg, scene, 1, stats, warnings);
}

Image GlRenderer::render_repeated(const RenderConfig& cfg, const FrameScene& scene, int repeats, GlStats* stats,
                                  std::vector<std::string>* warnings) {
  auto& im = *impl_;
  im.make_current();
  {
    // The path tracer's camera check, on a quickly built BVH: an opaque mesh around the camera is an error.
    if (!im.embree) im.embree = std::make_unique<EmbreeDevice>(0, "");
    const SceneBvh bvh(*im.embree, scene, cfg, false, RTC_BUILD_QUALITY_LOW);
    camera_media(bvh, scene, cfg, warnings);
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<GpuMesh> meshes;
  TriMesh floor;
  Eigen::AlignedBox3f box;
  box.extend(cfg.camera.position);
  for (const auto& sm : scene.meshes) {
    GpuMesh g;
    upload(g, sm.mesh);
    g.material = sm.material;
    const Eigen::AlignedBox3f b = sm.mesh.bounds();
    g.view_distance = (b.center() - cfg.camera.position).norm();
    box.extend(b);
    meshes.push_back(g);
  }
  if (cfg.floor.enabled) {
    const float e = cfg.floor.extent, y = scene.floor_height;
    floor.positions = {{-e, y, e}, {e, y, e}, {e, y, -e}, {-e, y, -e}};
    floor.normals.assign(4, Eigen::Vector3f::UnitY());
    floor.triangles = {{0, 1, 2}, {0, 2, 3}};
    GpuMesh g;
    upload(g, floor);
    g.material = cfg.floor.material;
    g.floor = true;
    meshes.push_back(g);
  }
  const auto t1 = std::chrono::steady_clock::now();
  // Depth range from the meshes' extent as seen from the camera (the floor, much larger, is depth-clamped).
  float far_plane = 0.0f;
  for (int i = 0; i < 8; ++i)
    far_plane = std::max(far_plane, (box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(i)) - cfg.camera.position).norm());
  far_plane = std::max(far_plane * 1.01f, 1e-2f);
  // 24-bit depth resolves about z^2 / (near 2^24): near = far / 1000 keeps the liquids' thickness (a depth
  // difference) accurate to micrometres at a few metres, and clips only what is within far / 1000 of the camera.
  const float near_plane = std::max(far_plane * 1e-3f, 1e-4f);
  std::vector<std::uint8_t> rgb;
  for (int r = 0; r < std::max(1, repeats); ++r) rgb = im.draw(cfg, meshes, near_plane, far_plane);
  const auto t2 = std::chrono::steady_clock::now();
  for (auto& g : meshes) release(g);
  if (stats) {
    stats->upload_seconds = std::chrono::duration<double>(t1 - t0).count();
    stats->draw_seconds = std::chrono::duration<double>(t2 - t1).count();
  }
  return from_srgb8(cfg.camera.width, cfg.camera.height, rgb);
}

}  // namespace mpsfx::render
