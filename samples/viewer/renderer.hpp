// SPDX-License-Identifier: Apache-2.0
// Draws a Scene with OpenGL 3.3 core (functions loaded by libepoxy): shaded frustums and spheres
// with two directional lights, flat two-sided palm polygons, and lines.
#pragma once

#include <epoxy/gl.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "viewer/scene.hpp"

namespace gk::viewer {

/// The clear colour of the 3D view, 0..1 (the test reads it from the sidecar as 0..255).
constexpr std::array<float, 3> kBackgroundRgb = {0.86f, 0.88f, 0.91f};

class Renderer {
 public:
  /// Compiles the shaders and uploads the meshes; throws std::runtime_error with the GL log.
  Renderer();
  ~Renderer();
  Renderer(const Renderer &) = delete;
  Renderer &operator=(const Renderer &) = delete;

  /// Draws @p scene into @p viewport (window pixels, origin top left) of a framebuffer
  /// @p framebuffer_height pixels tall: clears that area to kBackgroundRgb first.
  void draw(const Scene &scene, const Mat4 &view, const Mat4 &projection, Vec3 eye,
            const Rect &viewport, int framebuffer_height);

 private:
  struct Mesh {
    GLuint vao = 0, vbo = 0, ebo = 0;
    GLsizei index_count = 0;
  };
  void upload_meshes();
  void draw_lines(const std::vector<Line> &lines, const Mat4 &view_projection);

  GLuint frustum_program_ = 0, sphere_program_ = 0, flat_program_ = 0, line_program_ = 0;
  Mesh frustum_, sphere_;
  GLuint dynamic_vao_ = 0, dynamic_vbo_ = 0;
  std::vector<float> scratch_;  ///< dynamic vertices, reserved once
};

}  // namespace gk::viewer
