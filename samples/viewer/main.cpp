// SPDX-License-Identifier: Apache-2.0
// gk_viewer: both arms and hands in 3D from the live pose of any device URI.
//
//   gk_viewer [URI] [--screenshot PATH [--sidecar JSON]] [--frames N] [--bench] ...
//
// Uses only the public C API (sdk/include/glovekit/glovekit.h). See samples/viewer/README.md.
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <epoxy/gl.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_opengl3.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <stdexcept>
#include <string>
#include <vector>

#include "viewer/capture.hpp"
#include "viewer/renderer.hpp"
#include "viewer/scene.hpp"
#include "viewer/session.hpp"
#include "viewer/ui.hpp"

namespace {

using namespace gk::viewer;

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

struct Options {
  // The simulated gloves with their default, realistic sensor errors, as a new glove: the default
  // script begins with the pose calibration's holds.
  // auto://: the local GloveKit service when one runs, else sim://.
  std::string uri = "auto://";
  std::string screenshot;
  std::string sidecar;
  std::string frames_text;
  long frames = 0;  ///< 0: run until the window is closed
  bool bench = false;
  bool wait_for_end = false;
  std::string record;
  std::string size_text = "1280x720";
  int width = 1280, height = 720;
  long samples = 4;  ///< multisampling of the window (0: none)
  bool no_auto_calibrate = false;
  bool manual_finish = false;
  double recenter_after_s = -1.0;  ///< --recenter S: press Re-centre S s after every pose (<0: no)
  bool axes = false, no_traces = false, no_grid = false, no_body = false;
  std::string follow = "none";  ///< --follow none|left|right: the camera follows that hand
  double pose_timeout_s = 60.0;
};

/// A positive whole number, or nothing.
bool parse_positive(const std::string &text, long &out) {
  if (text.empty()) return false;
  char *end = nullptr;
  errno = 0;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (*end != '\0' || errno != 0 || v <= 0) return false;
  out = v;
  return true;
}

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

void validate(Options &o) {
  if (!o.frames_text.empty() && !parse_positive(o.frames_text, o.frames)) {
    throw UsageError("--frames: '" + o.frames_text + "' is not a positive whole number of frames");
  }
  long w = 0, h = 0;
  const auto x = o.size_text.find('x');
  if (x == std::string::npos || !parse_positive(o.size_text.substr(0, x), w) ||
      !parse_positive(o.size_text.substr(x + 1), h) || w < 640 || h < 400 || w > 8192 || h > 8192) {
    throw UsageError("--size: '" + o.size_text + "' is not WIDTHxHEIGHT of at least 640x400");
  }
  o.width = static_cast<int>(w);
  o.height = static_cast<int>(h);
  if (!o.sidecar.empty() && o.screenshot.empty()) {
    throw UsageError("--sidecar needs --screenshot (it describes the screenshot)");
  }
  if (o.bench && o.frames == 0) o.frames = 300;
  if (!o.screenshot.empty() && o.frames == 0) {
    throw UsageError("--screenshot needs --frames N: how many frames to render before the capture");
  }
  if (o.samples < 0 || o.samples > 16) throw UsageError("--samples must be 0..16");
  if (!(o.pose_timeout_s > 0.0)) throw UsageError("--pose-timeout must be > 0 s");
  if (o.follow != "none" && o.follow != "left" && o.follow != "right") {
    throw UsageError("--follow: must be none, left or right, got '" + o.follow + "'");
  }
}

std::string g_glfw_error;
void on_glfw_error(int code, const char *message) {
  g_glfw_error = std::string(message) + " (GLFW error " + std::to_string(code) + ")";
}

/// gk_init()/gk_shutdown() for the life of main().
struct Library {
  Library() { check(gk_init(nullptr), "gk_init"); }
  ~Library() { gk_shutdown(); }
  Library(const Library &) = delete;
  Library &operator=(const Library &) = delete;
};

/// The window, its GL context and Dear ImGui; torn down in order on every exit.
struct Window {
  GLFWwindow *window = nullptr;
  bool imgui_glfw = false, imgui_gl = false;
  Window(int width, int height, const std::string &title, bool vsync, int samples) {
    glfwSetErrorCallback(on_glfw_error);
    if (glfwInit() == GLFW_FALSE) {
      throw std::runtime_error("cannot open a window: " + g_glfw_error +
                               " (no display? without one, run under `xvfb-run -a`)");
    }
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    glfwWindowHint(GLFW_SAMPLES, samples);
    window = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
    if (window == nullptr) {
      glfwTerminate();
      throw std::runtime_error("cannot create an OpenGL 3.3 core window: " + g_glfw_error);
    }
    glfwMakeContextCurrent(window);
    glfwSwapInterval(vsync ? 1 : 0);
    if (epoxy_gl_version() < 33) {
      const int v = epoxy_gl_version();
      glfwDestroyWindow(window);
      glfwTerminate();
      throw std::runtime_error("the OpenGL context is version " + std::to_string(v / 10) + "." +
                               std::to_string(v % 10) + ", 3.3 is needed");
    }
    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini next to the user's files
    ImGui::StyleColorsDark();
    imgui_glfw = ImGui_ImplGlfw_InitForOpenGL(window, true);
    imgui_gl = ImGui_ImplOpenGL3_Init("#version 330 core");
    if (!imgui_glfw || !imgui_gl) {
      close();
      throw std::runtime_error("cannot set up Dear ImGui's GLFW and OpenGL 3 backends");
    }
  }
  void close() {
    if (imgui_gl) ImGui_ImplOpenGL3_Shutdown();
    if (imgui_glfw) ImGui_ImplGlfw_Shutdown();
    if (ImGui::GetCurrentContext() != nullptr) ImGui::DestroyContext();
    imgui_gl = imgui_glfw = false;
    if (window != nullptr) glfwDestroyWindow(window);
    window = nullptr;
    glfwTerminate();
  }
  ~Window() { close(); }
  Window(const Window &) = delete;
  Window &operator=(const Window &) = delete;
};

/// Mouse in the 3D view: left drag orbits, right or middle drag pans, the wheel zooms.
void handle_camera_input(OrbitCamera &camera, const Rect &view) {
  ImGuiIO &io = ImGui::GetIO();
  if (io.WantCaptureMouse) return;
  const ImVec2 m = io.MousePos;
  const bool inside =
      m.x >= static_cast<float>(view.x) && m.x < static_cast<float>(view.x + view.width) &&
      m.y >= static_cast<float>(view.y) && m.y < static_cast<float>(view.y + view.height);
  if (ImGui::IsMouseDragging(ImGuiMouseButton_Left)) camera.orbit(io.MouseDelta.x, io.MouseDelta.y);
  if (ImGui::IsMouseDragging(ImGuiMouseButton_Right) ||
      ImGui::IsMouseDragging(ImGuiMouseButton_Middle)) {
    camera.pan(io.MouseDelta.x, io.MouseDelta.y, static_cast<float>(view.height));
  }
  if (inside && io.MouseWheel != 0.0f) camera.zoom(io.MouseWheel);
}

/// The F key (outside a text field) cycles what the camera follows: off, left hand, right hand.
/// Polled with edge detection: Dear ImGui 1.86 names no F key.
void handle_follow_key(GLFWwindow *window, UiState &ui, bool &was_down) {
  const bool down = glfwGetKey(window, GLFW_KEY_F) == GLFW_PRESS;
  if (down && !was_down && !ImGui::GetIO().WantCaptureKeyboard) {
    ui.follow = ui.follow == Follow::kNone   ? Follow::kLeft
                : ui.follow == Follow::kLeft ? Follow::kRight
                                             : Follow::kNone;
  }
  was_down = down;
}

/// Following a hand: the orbit camera turns about that side's palm (gk_hand_pose, body frame),
/// so the hand stays in the middle of the view while the user orbits and zooms about it. On
/// the start of a follow the eye comes to 0.6 m if it was farther, so the hand fills the view.
void follow_hand(OrbitCamera &camera, const Session &session, Follow follow, Follow &previous) {
  if (follow != Follow::kNone) {
    const SideState &st = session.side(follow == Follow::kLeft ? GK_SIDE_LEFT : GK_SIDE_RIGHT);
    if (st.present && st.have_pose) {
      const float *p = st.pose.joints[GK_JOINT_PALM].position_m;
      camera.target = {p[0], p[1], p[2]};
      if (follow != previous) camera.distance_m = std::min(camera.distance_m, 0.6f);
    }
  } else if (previous != Follow::kNone) {
    camera.target = OrbitCamera{}.target;  // back to the whole body
    camera.distance_m = OrbitCamera{}.distance_m;
  }
  previous = follow;
}

/// CPU time of the whole process (every thread, llvmpipe's rasteriser threads too), ms: unlike
/// the wall-clock time, hardly changed by other programs' load on the machine.
double process_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

std::string no_pose_reason(const Session &session) {
  std::string why;
  for (gk_side s : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    const SideState &st = session.side(s);
    if (!st.present || st.have_pose) continue;
    why += std::string(s == GK_SIDE_LEFT ? " left: " : " right: ") + st.pose_message + ";";
  }
  if (const gk_calibration_report *r = session.last_report(); r != nullptr && r->ok == 0) {
    why += std::string(" last calibration refused: ") + r->message;
  }
  return why;
}

int run(const Options &o) {
  // Everything that can be refused is refused before a window opens: the output path, the URI.
  if (!o.screenshot.empty()) {
    if (const std::string why = check_writable(o.screenshot); !why.empty()) {
      std::fprintf(stderr, "gk_viewer: cannot write the screenshot '%s': %s\n",
                   o.screenshot.c_str(), why.c_str());
      return kExitFailure;
    }
  }
  if (!o.record.empty()) {
    if (const std::string why = check_writable(o.record); !why.empty()) {
      std::fprintf(stderr, "gk_viewer: cannot record to '%s': %s\n", o.record.c_str(), why.c_str());
      return kExitFailure;
    }
  }
  if (!o.sidecar.empty()) {
    if (const std::string why = check_writable(o.sidecar); !why.empty()) {
      std::fprintf(stderr, "gk_viewer: cannot write the sidecar '%s': %s\n", o.sidecar.c_str(),
                   why.c_str());
      return kExitFailure;
    }
  }
  Library library;
  Session session;
  UiState ui;
  ui.auto_calibrate = !o.no_auto_calibrate;
  ui.scene.axes = o.axes;
  ui.scene.traces = !o.no_traces;
  ui.scene.grid = !o.no_grid;
  ui.scene.body = !o.no_body;
  std::snprintf(ui.uri, sizeof ui.uri, "%s", o.uri.c_str());
  ui.follow = o.follow == "left"    ? Follow::kLeft
              : o.follow == "right" ? Follow::kRight
                                    : Follow::kNone;
  Follow followed = Follow::kNone;
  bool follow_key_down = false;
  // Throws with the library's message.
  session.open(o.uri, ui.auto_calibrate, o.record, !o.manual_finish);
  ui.status = session.uri().rfind("service://", 0) == 0
                  ? "using the GloveKit service at " + session.uri()
                  : "opened " + session.uri();
  if (!o.record.empty()) {
    ui.status += ", recording (to the file named above)";
    std::snprintf(ui.record_path, sizeof ui.record_path, "%s", o.record.c_str());
  }

  Window win(o.width, o.height, "GloveKit viewer - " + o.uri, o.frames == 0,
             static_cast<int>(o.samples));
  Renderer renderer;
  OrbitCamera camera;
  Scene scene;
  Traces traces[2];
  std::vector<double> render_ms, interval_ms;
  render_ms.reserve(static_cast<std::size_t>(o.frames));
  interval_ms.reserve(static_cast<std::size_t>(o.frames));
  const auto started = std::chrono::steady_clock::now();
  auto last_swap = started;
  long counted = 0;
  double cpu_at_first_counted_ms = 0.0;
  bool recenter_pressed = false;
  double first_pose_ms = -1.0;
  bool recenter_reported = false;

  while (glfwWindowShouldClose(win.window) == GLFW_FALSE) {
    glfwPollEvents();
    session.poll();
    if (o.manual_finish && session.calibration_all_done()) {
      // What the Finish button does, as soon as it would be enabled.
      ui.status = session.calibration_finish();
      std::printf("gk_viewer: finished the calibration: %s\n", ui.status.c_str());
    }
    if (session.every_side_has_pose() && first_pose_ms < 0.0) first_pose_ms = ms_since(started);
    if (o.recenter_after_s >= 0.0 && !recenter_pressed && first_pose_ms >= 0.0 &&
        ms_since(started) - first_pose_ms >= 1000.0 * o.recenter_after_s) {
      // What the Re-centre button does; its outcome reaches ui.status through the bar.
      ui.status = session.recenter_start();
      recenter_pressed = true;
      std::printf("gk_viewer: %s\n", ui.status.c_str());
    }
    if (recenter_pressed && !recenter_reported && !session.recentering() &&
        ui.status.rfind("re-centre", 0) == 0 && ui.status.rfind("re-centring", 0) != 0) {
      std::printf("gk_viewer: %s\n", ui.status.c_str());
      std::fflush(stdout);
      recenter_reported = true;
    }
    // Frames count towards --frames once every glove has a pose: the capture shows the hands.
    // With --wait-for-end, once the streams are over too: the capture shows the last pose.
    const bool ready =
        session.every_side_has_pose() && (!o.wait_for_end || session.every_stream_ended());
    if (o.frames > 0 && !ready) {
      if (session.every_stream_ended()) {
        std::fprintf(stderr, "gk_viewer: the stream ended before every glove had a pose:%s\n",
                     no_pose_reason(session).c_str());
        return kExitFailure;
      }
      if (ms_since(started) > 1000.0 * o.pose_timeout_s) {
        if (session.every_side_has_pose()) {
          std::fprintf(stderr, "gk_viewer: --wait-for-end: the streams did not end within %.0f s\n",
                       o.pose_timeout_s);
        } else {
          std::fprintf(stderr, "gk_viewer: no pose of every glove within %.0f s:%s\n",
                       o.pose_timeout_s, no_pose_reason(session).c_str());
        }
        return kExitFailure;
      }
    }

    int fb_w = 0, fb_h = 0;
    glfwGetFramebufferSize(win.window, &fb_w, &fb_h);
    const auto t0 = std::chrono::steady_clock::now();
    const double cpu_before_frame_ms = process_cpu_ms();
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    handle_follow_key(win.window, ui, follow_key_down);
    // Each glove's panel beside its arm as this camera draws it (the previous frame's camera:
    // the panels are laid out before this frame's mouse input moves it).
    ui.left_panel_right = left_drawn_on_right(camera, ui.left_panel_right);
    draw_ui(session, ui, fb_w, fb_h);
    const Rect view = view_rect(fb_w, fb_h);
    if (ui.reset_camera) {
      camera = OrbitCamera{};
      ui.follow = Follow::kNone;
      followed = Follow::kNone;
    }
    ui.reset_camera = false;
    handle_camera_input(camera, view);
    follow_hand(camera, session, ui.follow, followed);
    ImGui::Render();

    const gk_hand_pose *poses[2] = {nullptr, nullptr};
    const Traces *trace_ptrs[2] = {nullptr, nullptr};
    for (gk_side s : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
      const SideState &st = session.side(s);
      if (!st.present || !st.have_pose) continue;
      poses[s] = &st.pose;
      session.copy_traces(s, traces[s]);
      trace_ptrs[s] = &traces[s];
    }
    build_scene(scene, poses, trace_ptrs, ui.scene);
    glViewport(0, 0, fb_w, fb_h);
    glClearColor(0.08f, 0.08f, 0.1f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    const float aspect = static_cast<float>(view.width) / static_cast<float>(view.height);
    renderer.draw(scene, camera.view(), camera.projection(aspect), camera.eye(), view, fb_h);
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    if (o.frames > 0) glFinish();  // the measured time includes the GPU's (llvmpipe's) work
    const double this_render_ms = ms_since(t0);
    ui.frame_ms = ui.frame_ms == 0.0 ? this_render_ms : 0.95 * ui.frame_ms + 0.05 * this_render_ms;

    if (o.frames > 0 && ready) {
      if (counted == 0) {
        std::printf("gk_viewer: every glove has a pose %.2f s after the start\n",
                    ms_since(started) / 1000.0);
        cpu_at_first_counted_ms = cpu_before_frame_ms;
      }
      ++counted;
      render_ms.push_back(this_render_ms);
      if (counted == o.frames) {
        const FrameTimes t = summarize(render_ms, interval_ms);
        std::printf(
            "gk_viewer: %zu frames at %dx%d (3D view %dx%d): render mean %.2f ms, median %.2f, "
            "p95 %.2f, max %.2f (scene + panels, to glFinish); frame interval mean %.2f ms\n",
            t.frames, fb_w, fb_h, view.width, view.height, t.render_mean_ms, t.render_median_ms,
            t.render_p95_ms, t.render_max_ms, t.interval_mean_ms);
        std::printf(
            "gk_viewer: process CPU time %.2f ms per frame (all threads: rendering, "
            "llvmpipe, the device's stream threads)\n",
            (process_cpu_ms() - cpu_at_first_counted_ms) / static_cast<double>(counted));
        if (session.recording()) {
          const std::string done = session.record_stop();
          if (!done.starts_with("recorded ")) throw std::runtime_error(done);
          std::printf("gk_viewer: %s\n", done.c_str());
        }
        if (!o.screenshot.empty()) {
          std::vector<uint8_t> rgb(static_cast<std::size_t>(fb_w) * fb_h * 3);
          glPixelStorei(GL_PACK_ALIGNMENT, 1);
          glReadBuffer(GL_BACK);
          glReadPixels(0, 0, fb_w, fb_h, GL_RGB, GL_UNSIGNED_BYTE, rgb.data());
          if (const std::string why = write_png(o.screenshot, rgb, fb_w, fb_h); !why.empty()) {
            std::fprintf(stderr, "gk_viewer: cannot write the screenshot '%s': %s\n",
                         o.screenshot.c_str(), why.c_str());
            return kExitFailure;
          }
          std::printf("gk_viewer: wrote %s\n", o.screenshot.c_str());
          if (!o.sidecar.empty()) {
            SidecarInput in;
            in.uri = session.uri();
            in.width = fb_w;
            in.height = fb_h;
            in.viewport = view;
            in.camera = camera;
            in.poses[0] = poses[0];
            in.poses[1] = poses[1];
            in.scene = &scene;
            in.times = t;
            in.follow = follow_name(ui.follow);
            for (gk_side s : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
              in.panels[s] = {panel_x(ui, s, fb_w), 0, kSidePanelWidth, fb_h};
            }
            if (const std::string why = write_sidecar(o.sidecar, in); !why.empty()) {
              std::fprintf(stderr, "gk_viewer: cannot write the sidecar '%s': %s\n",
                           o.sidecar.c_str(), why.c_str());
              return kExitFailure;
            }
            std::printf("gk_viewer: wrote %s\n", o.sidecar.c_str());
          }
        }
        return kExitOk;
      }
    }
    glfwSwapBuffers(win.window);
    const auto now = std::chrono::steady_clock::now();
    if (o.frames > 0 && ready && counted > 1) {
      interval_ms.push_back(std::chrono::duration<double, std::milli>(now - last_swap).count());
    }
    last_swap = now;
  }
  return kExitOk;
}

}  // namespace

int main(int argc, char **argv) {
  Options o;
  CLI::App app{"gk_viewer: both arms and hands in 3D from the live pose of a GloveKit device"};
  app.add_option("uri,--uri", o.uri,
                 "Device URI (auto://, sim://..., replay://PATH, serial://..., hid://..., "
                 "service://); default auto://: the local GloveKit service if one runs, else "
                 "sim:// (the simulated gloves with their default sensor errors)");
  app.add_option("--screenshot", o.screenshot,
                 "Render --frames N frames once every glove has a pose, write this PNG, exit");
  app.add_option("--sidecar", o.sidecar,
                 "With --screenshot: also write the rendered pose, shapes and camera as JSON");
  app.add_option("--frames", o.frames_text, "Frames to render (counted from the first pose)");
  app.add_flag("--wait-for-end", o.wait_for_end,
               "With --frames: count frames only once every stream has ended (a recording, "
               "sim://?frames=N), so the capture shows the last pose");
  app.add_option("--record", o.record,
                 "Record the raw stream from the start into this .gkrec file (replay://PATH)");
  app.add_flag("--bench", o.bench, "Print frame-time figures (300 frames unless --frames)");
  app.add_option("--samples", o.samples, "Multisampling of the window, 0..16 (default 4)");
  app.add_option("--size", o.size_text, "Window size WIDTHxHEIGHT (default 1280x720)");
  app.add_flag("--no-auto-calibrate", o.no_auto_calibrate,
               "Do not start a pose calibration when a glove has none");
  app.add_option("--recenter", o.recenter_after_s,
                 "S seconds after every glove has a pose, press Re-centre (as the button does) "
                 "and print its outcome");
  app.add_flag("--manual-finish", o.manual_finish,
               "The automatic pose calibration does not finish by itself: the viewer finishes "
               "it, as the Finish button does, once every glove is done");
  app.add_option("--follow", o.follow,
                 "The camera follows a hand: none (default), left or right; in the window the "
                 "bar's follow buttons and the F key (off, left, right)");
  app.add_flag("--axes", o.axes, "Draw every joint's frame");
  app.add_flag("--no-traces", o.no_traces, "Do not draw the fingertip traces");
  app.add_flag("--no-grid", o.no_grid, "Do not draw the floor grid");
  app.add_flag("--no-body", o.no_body, "Do not draw the torso and head");
  app.add_option("--pose-timeout", o.pose_timeout_s,
                 "With --frames: longest wait for every glove's first pose (and with "
                 "--wait-for-end for the streams' end), s (default 60)");
  try {
    app.parse(argc, argv);
    validate(o);
  } catch (const CLI::CallForHelp &e) {
    return app.exit(e);
  } catch (const CLI::ParseError &e) {
    std::fprintf(stderr, "gk_viewer: %s\nRun with --help for the options.\n", e.what());
    return kExitUsage;
  } catch (const UsageError &e) {
    std::fprintf(stderr, "gk_viewer: %s\nRun with --help for the options.\n", e.what());
    return kExitUsage;
  }
  try {
    return run(o);
  } catch (const std::exception &e) {
    std::fprintf(stderr, "gk_viewer: %s\n", e.what());
    return kExitFailure;
  }
}
