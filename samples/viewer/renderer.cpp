// SPDX-License-Identifier: Apache-2.0
#include "viewer/renderer.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace gk::viewer {

namespace {

// Lighting shared by the shaded shapes: a light from the eye tilted upwards (so whatever the
// orbit shows is lit), a weak fill from below behind, ambient 0.3 and a small highlight.
constexpr const char *kShadeGlsl = R"(
uniform vec3 u_color;
uniform vec3 u_eye;
vec3 shade(vec3 n, vec3 p) {
  vec3 v = normalize(u_eye - p);
  vec3 key = normalize(v + vec3(0.0, 0.9, 0.0));
  vec3 fill = normalize(-v + vec3(0.0, -0.4, 0.0));
  float diffuse = 0.62 * max(dot(n, key), 0.0) + 0.18 * max(dot(n, fill), 0.0);
  float highlight = 0.18 * pow(max(dot(n, normalize(key + v)), 0.0), 32.0);
  return u_color * (0.3 + diffuse) + vec3(highlight);
}
)";

constexpr const char *kFrustumVertex = R"(#version 330 core
layout(location = 0) in vec3 a_unit;  // (cos, sin, t): a ring point at t = 0 (a) or 1 (b)
uniform mat4 u_view_projection;
uniform vec3 u_a;
uniform vec3 u_b;
uniform float u_radius_a;
uniform float u_radius_b;
out vec3 v_normal;
out vec3 v_position;
void main() {
  vec3 axis = u_b - u_a;
  float len = max(length(axis), 1e-6);
  vec3 d = axis / len;
  vec3 helper = abs(d.y) < 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
  vec3 ex = normalize(cross(d, helper));
  vec3 ey = cross(d, ex);
  vec3 radial = ex * a_unit.x + ey * a_unit.y;
  float r = mix(u_radius_a, u_radius_b, a_unit.z);
  v_position = u_a + axis * a_unit.z + radial * r;
  // The cone's surface normal leans back along the axis by the taper.
  v_normal = normalize(radial - d * ((u_radius_b - u_radius_a) / len));
  gl_Position = u_view_projection * vec4(v_position, 1.0);
}
)";

constexpr const char *kSphereVertex = R"(#version 330 core
layout(location = 0) in vec3 a_unit;  // a point of the unit sphere
uniform mat4 u_view_projection;
uniform vec3 u_centre;
uniform float u_radius;
out vec3 v_normal;
out vec3 v_position;
void main() {
  v_normal = a_unit;
  v_position = u_centre + a_unit * u_radius;
  gl_Position = u_view_projection * vec4(v_position, 1.0);
}
)";

constexpr const char *kFlatVertex = R"(#version 330 core
layout(location = 0) in vec3 a_position;
uniform mat4 u_view_projection;
uniform vec3 u_normal;
out vec3 v_normal;
out vec3 v_position;
void main() {
  v_normal = u_normal;
  v_position = a_position;
  gl_Position = u_view_projection * vec4(a_position, 1.0);
}
)";

constexpr const char *kShadedFragmentHead = R"(#version 330 core
in vec3 v_normal;
in vec3 v_position;
out vec4 o_color;
)";

constexpr const char *kShadedFragmentMain = R"(
void main() {
  vec3 n = normalize(v_normal);
  if (!gl_FrontFacing) n = -n;  // the palm polygon is seen from both sides
  o_color = vec4(shade(n, v_position), 1.0);
}
)";

constexpr const char *kLineVertex = R"(#version 330 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_color;
uniform mat4 u_view_projection;
out vec3 v_color;
void main() {
  v_color = a_color;
  gl_Position = u_view_projection * vec4(a_position, 1.0);
}
)";

constexpr const char *kLineFragment = R"(#version 330 core
in vec3 v_color;
out vec4 o_color;
void main() { o_color = vec4(v_color, 1.0); }
)";

GLuint compile(GLenum type, const std::string &source) {
  const GLuint shader = glCreateShader(type);
  const char *text = source.c_str();
  glShaderSource(shader, 1, &text, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok == 0) {
    char log[2048] = {};
    glGetShaderInfoLog(shader, sizeof log, nullptr, log);
    glDeleteShader(shader);
    throw std::runtime_error(std::string("OpenGL shader compilation failed: ") + log);
  }
  return shader;
}

GLuint link(const std::string &vertex, const std::string &fragment) {
  const GLuint vs = compile(GL_VERTEX_SHADER, vertex);
  const GLuint fs = compile(GL_FRAGMENT_SHADER, fragment);
  const GLuint program = glCreateProgram();
  glAttachShader(program, vs);
  glAttachShader(program, fs);
  glLinkProgram(program);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (ok == 0) {
    char log[2048] = {};
    glGetProgramInfoLog(program, sizeof log, nullptr, log);
    glDeleteProgram(program);
    throw std::runtime_error(std::string("OpenGL program link failed: ") + log);
  }
  return program;
}

GLint uniform(GLuint program, const char *name) { return glGetUniformLocation(program, name); }

void set_vec3(GLuint program, const char *name, Vec3 v) {
  glUniform3f(uniform(program, name), v.x, v.y, v.z);
}
void set_rgb(GLuint program, const char *name, const std::array<float, 3> &c) {
  glUniform3f(uniform(program, name), c[0], c[1], c[2]);
}

}  // namespace

Renderer::Renderer() {
  const std::string shaded_fragment =
      std::string(kShadedFragmentHead) + kShadeGlsl + kShadedFragmentMain;
  frustum_program_ = link(kFrustumVertex, shaded_fragment);
  sphere_program_ = link(kSphereVertex, shaded_fragment);
  flat_program_ = link(kFlatVertex, shaded_fragment);
  line_program_ = link(kLineVertex, kLineFragment);
  upload_meshes();
  glGenVertexArrays(1, &dynamic_vao_);
  glGenBuffers(1, &dynamic_vbo_);
  glBindVertexArray(dynamic_vao_);
  glBindBuffer(GL_ARRAY_BUFFER, dynamic_vbo_);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                        reinterpret_cast<const void *>(3 * sizeof(float)));
  glBindVertexArray(0);
  scratch_.reserve(6 * 2 * (2 * kTips * kTracePoints + 2 * GK_JOINT_COUNT * 3 + 64));
  if (const GLenum e = glGetError(); e != GL_NO_ERROR) {
    throw std::runtime_error("OpenGL error " + std::to_string(e) +
                             " while setting up the renderer");
  }
}

Renderer::~Renderer() {
  for (Mesh *m : {&frustum_, &sphere_}) {
    glDeleteVertexArrays(1, &m->vao);
    glDeleteBuffers(1, &m->vbo);
    glDeleteBuffers(1, &m->ebo);
  }
  glDeleteVertexArrays(1, &dynamic_vao_);
  glDeleteBuffers(1, &dynamic_vbo_);
  for (GLuint p : {frustum_program_, sphere_program_, flat_program_, line_program_}) {
    glDeleteProgram(p);
  }
}

void Renderer::upload_meshes() {
  auto upload = [](Mesh &mesh, const std::vector<float> &vertices,
                   const std::vector<GLuint> &indices) {
    glGenVertexArrays(1, &mesh.vao);
    glGenBuffers(1, &mesh.vbo);
    glGenBuffers(1, &mesh.ebo);
    glBindVertexArray(mesh.vao);
    glBindBuffer(GL_ARRAY_BUFFER, mesh.vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices.size() * sizeof(float)),
                 vertices.data(), GL_STATIC_DRAW);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, mesh.ebo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(indices.size() * sizeof(GLuint)),
                 indices.data(), GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), nullptr);
    glBindVertexArray(0);
    mesh.index_count = static_cast<GLsizei>(indices.size());
  };
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  {
    constexpr GLuint kSlices = 32;
    std::vector<float> v;
    std::vector<GLuint> idx;
    for (GLuint i = 0; i < kSlices; ++i) {
      const double a = kTwoPi * i / kSlices;
      for (float t : {0.0f, 1.0f}) {
        v.insert(v.end(), {static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a)), t});
      }
    }
    for (GLuint i = 0; i < kSlices; ++i) {
      const GLuint j = (i + 1) % kSlices;
      idx.insert(idx.end(), {2 * i, 2 * j, 2 * i + 1, 2 * i + 1, 2 * j, 2 * j + 1});
    }
    upload(frustum_, v, idx);
  }
  {
    constexpr GLuint kStacks = 14, kSlices = 24;
    std::vector<float> v;
    std::vector<GLuint> idx;
    for (GLuint s = 0; s <= kStacks; ++s) {
      const double polar = std::numbers::pi * s / kStacks;
      for (GLuint i = 0; i < kSlices; ++i) {
        const double a = kTwoPi * i / kSlices;
        v.insert(v.end(), {static_cast<float>(std::sin(polar) * std::cos(a)),
                           static_cast<float>(std::cos(polar)),
                           static_cast<float>(std::sin(polar) * std::sin(a))});
      }
    }
    for (GLuint s = 0; s < kStacks; ++s) {
      for (GLuint i = 0; i < kSlices; ++i) {
        const GLuint j = (i + 1) % kSlices;
        const GLuint a = s * kSlices + i, b = s * kSlices + j;
        const GLuint c = (s + 1) * kSlices + i, d = (s + 1) * kSlices + j;
        idx.insert(idx.end(), {a, c, b, b, c, d});
      }
    }
    upload(sphere_, v, idx);
  }
}

void Renderer::draw_lines(const std::vector<Line> &lines, const Mat4 &view_projection) {
  if (lines.empty()) return;
  scratch_.clear();
  for (const Line &l : lines) {
    scratch_.insert(scratch_.end(), {l.a.x, l.a.y, l.a.z, l.rgb[0], l.rgb[1], l.rgb[2]});
    scratch_.insert(scratch_.end(), {l.b.x, l.b.y, l.b.z, l.rgb[0], l.rgb[1], l.rgb[2]});
  }
  glUseProgram(line_program_);
  glUniformMatrix4fv(uniform(line_program_, "u_view_projection"), 1, GL_FALSE,
                     view_projection.m.data());
  glBindVertexArray(dynamic_vao_);
  glBindBuffer(GL_ARRAY_BUFFER, dynamic_vbo_);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(scratch_.size() * sizeof(float)),
               scratch_.data(), GL_STREAM_DRAW);
  glDrawArrays(GL_LINES, 0, static_cast<GLsizei>(2 * lines.size()));
}

void Renderer::draw(const Scene &scene, const Mat4 &view, const Mat4 &projection, Vec3 eye,
                    const Rect &viewport, int framebuffer_height) {
  const GLint gl_y = framebuffer_height - viewport.y - viewport.height;  // GL's origin: bottom left
  glViewport(viewport.x, gl_y, viewport.width, viewport.height);
  glEnable(GL_SCISSOR_TEST);
  glScissor(viewport.x, gl_y, viewport.width, viewport.height);
  glClearColor(kBackgroundRgb[0], kBackgroundRgb[1], kBackgroundRgb[2], 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_BLEND);
  glDisable(GL_CULL_FACE);
  const Mat4 vp = projection * view;

  glUseProgram(frustum_program_);
  glUniformMatrix4fv(uniform(frustum_program_, "u_view_projection"), 1, GL_FALSE, vp.m.data());
  set_vec3(frustum_program_, "u_eye", eye);
  glBindVertexArray(frustum_.vao);
  for (const Capsule &c : scene.capsules) {
    set_rgb(frustum_program_, "u_color", material_rgb(c.material));
    set_vec3(frustum_program_, "u_a", c.a);
    set_vec3(frustum_program_, "u_b", c.b);
    glUniform1f(uniform(frustum_program_, "u_radius_a"), c.radius_a_m);
    glUniform1f(uniform(frustum_program_, "u_radius_b"), c.radius_b_m);
    glDrawElements(GL_TRIANGLES, frustum_.index_count, GL_UNSIGNED_INT, nullptr);
  }

  glUseProgram(sphere_program_);
  glUniformMatrix4fv(uniform(sphere_program_, "u_view_projection"), 1, GL_FALSE, vp.m.data());
  set_vec3(sphere_program_, "u_eye", eye);
  glBindVertexArray(sphere_.vao);
  for (const Sphere &s : scene.spheres) {
    set_rgb(sphere_program_, "u_color", material_rgb(s.material));
    set_vec3(sphere_program_, "u_centre", s.centre);
    glUniform1f(uniform(sphere_program_, "u_radius"), s.radius_m);
    glDrawElements(GL_TRIANGLES, sphere_.index_count, GL_UNSIGNED_INT, nullptr);
  }

  glUseProgram(flat_program_);
  glUniformMatrix4fv(uniform(flat_program_, "u_view_projection"), 1, GL_FALSE, vp.m.data());
  set_vec3(flat_program_, "u_eye", eye);
  glBindVertexArray(dynamic_vao_);
  glBindBuffer(GL_ARRAY_BUFFER, dynamic_vbo_);
  for (const Polygon &poly : scene.polygons) {
    if (poly.count < 3) continue;
    // A fan around the centroid; the normal by Newell's method, robust for a slightly bent palm.
    Vec3 centre, normal;
    for (std::size_t i = 0; i < poly.count; ++i) {
      const Vec3 a = poly.points[i], b = poly.points[(i + 1) % poly.count];
      centre = centre + a * (1.0f / static_cast<float>(poly.count));
      normal = normal + Vec3{(a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x),
                             (a.x - b.x) * (a.y + b.y)};
    }
    scratch_.clear();
    for (std::size_t i = 0; i <= poly.count; ++i) {
      const Vec3 p = i == 0 ? centre : poly.points[(i - 1) % poly.count];
      scratch_.insert(scratch_.end(), {p.x, p.y, p.z, 0.0f, 0.0f, 0.0f});
    }
    const Vec3 p = poly.points[0];
    scratch_.insert(scratch_.end(), {p.x, p.y, p.z, 0.0f, 0.0f, 0.0f});
    set_rgb(flat_program_, "u_color", material_rgb(poly.material));
    set_vec3(flat_program_, "u_normal", normalize(normal));
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(scratch_.size() * sizeof(float)),
                 scratch_.data(), GL_STREAM_DRAW);
    glDrawArrays(GL_TRIANGLE_FAN, 0, static_cast<GLsizei>(poly.count + 2));
  }

  draw_lines(scene.lines, vp);
  draw_lines(scene.trace_lines, vp);

  glBindVertexArray(0);
  glUseProgram(0);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_SCISSOR_TEST);
}

}  // namespace gk::viewer
