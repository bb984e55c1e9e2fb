// SPDX-License-Identifier: Apache-2.0
#include "viewer/ui.hpp"

#include <imgui.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <stdexcept>

namespace gk::viewer {

namespace {

constexpr ImGuiWindowFlags kPanelFlags = ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize |
                                         ImGuiWindowFlags_NoCollapse |
                                         ImGuiWindowFlags_NoSavedSettings;

const ImVec4 kGood{0.45f, 0.85f, 0.45f, 1.0f};
const ImVec4 kWarn{0.95f, 0.75f, 0.25f, 1.0f};
const ImVec4 kBad{1.0f, 0.4f, 0.35f, 1.0f};
const ImVec4 kDim{0.6f, 0.6f, 0.6f, 1.0f};

struct KindEntry {
  gk_calibration_kind kind;
  const char *label;
  const char *instructions;
};
// Instructions as in the CLI's wizard (samples/cli/cmd_calibrate.cpp) and docs/calibration.md.
const KindEntry kKinds[] = {
    {GK_CALIBRATION_SENSORS, "sensors",
     "Turn each hand and arm slowly through all orientations, pausing about 1 s in each (palm "
     "up and down, thumb up and down, fingers up and down, arm forward, to the side, hanging) "
     "until every unit is done, about a minute."},
    {GK_CALIBRATION_GYRO_BIAS, "gyro bias",
     "Keep both hands and arms completely still, anywhere, for about 3 s."},
    {GK_CALIBRATION_POSE, "pose",
     "1. N-pose, about 2 s: arms hanging straight down, palms facing the thighs, fingers "
     "straight and together, thumb against the index finger. 2. Forward pose, about 2 s: both "
     "straight arms raised to the front, horizontal, palms down. The holds are found by "
     "themselves."},
};

const char *source_name(gk_calibration_source s) {
  switch (s) {
    case GK_CALIBRATION_SOURCE_FACTORY:
      return "factory";
    case GK_CALIBRATION_SOURCE_HOST_FILE:
      return "host file";
    case GK_CALIBRATION_SOURCE_DEVICE:
      return "glove flash";
    case GK_CALIBRATION_SOURCE_SESSION:
      return "this session";
    case GK_CALIBRATION_SOURCE_DEVICE_FACTORY:
      return "factory (glove flash)";
    default:
      return "?";
  }
}

const char *pose_step_name(uint32_t step) {
  switch (step) {
    case 0:
      return "hold the N-pose";
    case 1:
      return "hold the forward pose";
    default:
      return "both holds found";
  }
}

void version_text(char *out, std::size_t n, uint32_t v) {
  std::snprintf(out, n, "%u.%u.%u", GK_VERSION_MAJOR_OF(v), GK_VERSION_MINOR_OF(v),
                GK_VERSION_PATCH_OF(v));
}

ImVec4 side_colour(gk_side side) {
  const std::array<float, 3> c =
      material_rgb(side == GK_SIDE_LEFT ? Material::kLeft : Material::kRight);
  return {c[0], c[1], c[2], 1.0f};
}

/// A swatch of the side's colour in the 3D view and its name: the colour key.
void colour_key(gk_side side) {
  ImGui::ColorButton(side == GK_SIDE_LEFT ? "##left colour" : "##right colour", side_colour(side),
                     ImGuiColorEditFlags_NoTooltip | ImGuiColorEditFlags_NoPicker,
                     {ImGui::GetTextLineHeight() * 1.6f, ImGui::GetTextLineHeight()});
  ImGui::SameLine();
  ImGui::TextColored(side_colour(side), side == GK_SIDE_LEFT ? "left" : "right");
}

void draw_side(const SideState &st, gk_side side, float x, float height, bool on_right) {
  ImGui::SetNextWindowPos({x, 0.0f}, ImGuiCond_Always);
  ImGui::SetNextWindowSize({static_cast<float>(kSidePanelWidth), height}, ImGuiCond_Always);
  const ImVec4 c = side_colour(side);
  // The title bar in the side's colour, darkened so that its white title stays readable.
  ImGui::PushStyleColor(ImGuiCol_TitleBg, ImVec4(c.x * 0.55f, c.y * 0.55f, c.z * 0.55f, 1.0f));
  ImGui::PushStyleColor(ImGuiCol_TitleBgActive, ImVec4(c.x * 0.7f, c.y * 0.7f, c.z * 0.7f, 1.0f));
  ImGui::Begin(side == GK_SIDE_LEFT ? "Left glove" : "Right glove", nullptr, kPanelFlags);
  ImGui::PopStyleColor(2);
  colour_key(side);
  ImGui::SameLine();
  ImGui::TextColored(kDim,
                     on_right ? "- its arm: right of the view" : "- its arm: left of the view");
  if (!st.present) {
    ImGui::TextColored(kDim, "not on this device");
    ImGui::End();
    return;
  }
  char fw[32];
  version_text(fw, sizeof fw, st.info.firmware_version);
  ImGui::Text("%s  fw %s  %.0f Hz", st.info.serial, fw, static_cast<double>(st.info.rate_hz));
  const bool streaming = st.link == GK_LINK_STATE_STREAMING;
  ImGui::Text("link:");
  ImGui::SameLine();
  ImGui::TextColored(streaming ? kGood : kWarn, "%s",
                     gk_link_state_string(st.link) + sizeof("GK_LINK_STATE_") - 1);
  ImGui::Text("rate %.1f Hz   frames %llu", st.stats.rate_hz,
              static_cast<unsigned long long>(st.stats.frames));
  const uint64_t errors = st.stats.crc_errors + st.stats.framing_errors + st.stats.frames_lost;
  ImGui::TextColored(errors == 0 ? kGood : kBad, "errors: crc %llu framing %llu lost %llu",
                     static_cast<unsigned long long>(st.stats.crc_errors),
                     static_cast<unsigned long long>(st.stats.framing_errors),
                     static_cast<unsigned long long>(st.stats.frames_lost));
  ImGui::Text("gaps %llu  skipped %llu B  disconnects %llu",
              static_cast<unsigned long long>(st.stats.gaps),
              static_cast<unsigned long long>(st.stats.bytes_skipped),
              static_cast<unsigned long long>(st.stats.disconnects));
  ImGui::TextWrapped(
      "calibration: sensors %s, pose %s%s", source_name(st.calibration_info.source),
      st.calibration_info.has_pose != 0 ? source_name(st.calibration_info.pose_source) : "none",
      st.calibration_info.unsaved != 0 ? " (unsaved)" : "");
  if (st.have_pose) {
    const bool all_valid = (st.pose.flags & GK_POSE_FLAG_ALL_VALID) != 0;
    ImGui::TextColored(all_valid ? kGood : kWarn, "pose: frame %llu%s%s",
                       static_cast<unsigned long long>(st.pose.index),
                       all_valid ? ", all joints valid" : ", some joints held",
                       (st.pose.flags & GK_POSE_FLAG_MAG_DISTURBED) != 0 ? ", mag disturbed" : "");
  } else {
    ImGui::PushStyleColor(ImGuiCol_Text, kWarn);
    ImGui::TextWrapped("no pose: %s", st.pose_message.c_str());
    ImGui::PopStyleColor();
  }

  // Per unit: what the last second's frames said (gk_stats::unit_flags).
  int saturated = 0, disturbed = 0, missing = 0;
  for (uint32_t f : st.stats.unit_flags) {
    saturated += (f & (GK_UNIT_FLAG_ACCEL_SATURATED | GK_UNIT_FLAG_GYRO_SATURATED |
                       GK_UNIT_FLAG_MAG_SATURATED)) != 0;
    disturbed += (f & GK_UNIT_FLAG_MAG_DISTURBED) != 0;
    missing += (f & GK_UNIT_FLAG_MISSING) != 0;
  }
  ImGui::PushStyleColor(ImGuiCol_Text, saturated + disturbed + missing == 0 ? kGood : kWarn);
  ImGui::TextWrapped("units: %d saturated, %d mag disturbed, %d missing", saturated, disturbed,
                     missing);
  ImGui::PopStyleColor();
  const bool running = st.calibration.kind != GK_CALIBRATION_NONE;
  const ImGuiTableFlags table_flags =
      ImGuiTableFlags_RowBg | ImGuiTableFlags_BordersInnerV | ImGuiTableFlags_SizingFixedFit;
  if (ImGui::BeginTable("units", running ? 4 : 3, table_flags)) {
    ImGui::TableSetupColumn("unit");
    ImGui::TableSetupColumn("sat");
    ImGui::TableSetupColumn("state");
    if (running) ImGui::TableSetupColumn("calibration", ImGuiTableColumnFlags_WidthStretch);
    ImGui::TableHeadersRow();
    for (int u = 0; u < GK_UNITS_PER_SIDE; ++u) {
      const uint32_t f = st.stats.unit_flags[u];
      ImGui::TableNextRow();
      ImGui::TableNextColumn();
      ImGui::TextUnformatted(gk_segment_name(static_cast<gk_segment>(u)));
      ImGui::TableNextColumn();
      char sat[4] = "---";
      if (f & GK_UNIT_FLAG_ACCEL_SATURATED) sat[0] = 'A';
      if (f & GK_UNIT_FLAG_GYRO_SATURATED) sat[1] = 'G';
      if (f & GK_UNIT_FLAG_MAG_SATURATED) sat[2] = 'M';
      ImGui::TextColored(sat[0] != '-' || sat[1] != '-' || sat[2] != '-' ? kBad : kDim, "%s", sat);
      ImGui::TableNextColumn();
      if (f & GK_UNIT_FLAG_MISSING) {
        ImGui::TextColored(kBad, "missing");
      } else if (f & GK_UNIT_FLAG_MAG_DISTURBED) {
        ImGui::TextColored(kWarn, "mag disturbed");
      } else if (f & GK_UNIT_FLAG_UNCALIBRATED) {
        ImGui::TextColored(kWarn, "uncalibrated");
      } else if (f & GK_UNIT_FLAG_AT_REST) {
        ImGui::TextColored(kGood, "ok, at rest");
      } else {
        ImGui::TextColored(kGood, "ok");
      }
      if (running) {
        ImGui::TableNextColumn();
        const gk_calibration_unit_status &us = st.calibration.units[u];
        ImGui::PushStyleColor(ImGuiCol_PlotHistogram, us.done != 0 ? kGood : kWarn);
        ImGui::ProgressBar(us.progress, {-1.0f, ImGui::GetTextLineHeight()}, "");
        ImGui::PopStyleColor();
      }
    }
    ImGui::EndTable();
  }
  if (running) {
    const gk_calibration_status &cs = st.calibration;
    ImGui::Separator();
    if (cs.kind == GK_CALIBRATION_POSE) {
      ImGui::Text("pose calibration: %s", pose_step_name(cs.step));
    } else {
      ImGui::Text("%s calibration", cs.kind == GK_CALIBRATION_SENSORS ? "sensor" : "gyro bias");
    }
    ImGui::Text("still for %.1f s, %llu frames%s", static_cast<double>(cs.still_s),
                static_cast<unsigned long long>(cs.frames), cs.done != 0 ? ", done" : "");
    // Why the side waits (the unit that moves and how fast, or how long the hold has lasted).
    if (cs.reason[0] != '\0') ImGui::TextWrapped("%s", cs.reason);
    ImGui::ProgressBar(cs.progress);
  }
  ImGui::End();
}

void draw_bar(Session &session, UiState &ui, const Rect &bar) {
  ImGui::SetNextWindowPos({static_cast<float>(bar.x), static_cast<float>(bar.y)}, ImGuiCond_Always);
  ImGui::SetNextWindowSize({static_cast<float>(bar.width), static_cast<float>(bar.height)},
                           ImGuiCond_Always);
  ImGui::Begin("Device", nullptr, kPanelFlags);
  const float field = std::max(120.0f, static_cast<float>(bar.width) - 190.0f);

  ImGui::SetNextItemWidth(field);
  ImGui::InputText("##uri", ui.uri, sizeof ui.uri);
  ImGui::SameLine();
  if (ImGui::Button("Open URI")) {
    try {
      session.open(ui.uri, ui.auto_calibrate);
      ui.status = session.uri().rfind("service://", 0) == 0
                      ? "using the GloveKit service at " + session.uri()
                      : "opened " + session.uri();
    } catch (const std::exception &e) {
      ui.status = e.what();
    }
  }

  ImGui::SetNextItemWidth(field);
  ImGui::InputText("##record", ui.record_path, sizeof ui.record_path);
  ImGui::SameLine();
  if (!session.recording()) {
    if (ImGui::Button("Record")) ui.status = session.record_start(ui.record_path);
  } else if (ImGui::Button("Stop recording")) {
    ui.status = session.record_stop();
  }

  ImGui::SetNextItemWidth(field);
  ImGui::InputText("##replay", ui.replay_path, sizeof ui.replay_path);
  ImGui::SameLine();
  if (ImGui::Button("Open replay")) {
    const std::string path = ui.replay_path;
    const std::string uri = path.rfind("replay://", 0) == 0 ? path : "replay://" + path;
    try {
      session.open(uri, ui.auto_calibrate);
      std::snprintf(ui.uri, sizeof ui.uri, "%s", uri.c_str());
      ui.status = "opened " + uri;
    } catch (const std::exception &e) {
      ui.status = e.what();
    }
  }

  // The calibration wizard: start a kind, watch each glove's progress in its panel, finish.
  ImGui::Text("calibrate:");
  for (int k = 0; k < 3; ++k) {
    ImGui::SameLine();
    ImGui::RadioButton(kKinds[k].label, &ui.calibration_kind, k);
  }
  ImGui::SameLine();
  ImGui::Checkbox("auto finish", &ui.auto_finish);
  const bool running = session.calibration_running();
  const bool all_done = session.calibration_all_done();
  ImGui::BeginDisabled(running || !session.is_open());
  if (ImGui::Button("Start")) {
    ui.status = session.calibration_start(kKinds[ui.calibration_kind].kind, ui.auto_finish);
  }
  ImGui::EndDisabled();
  ImGui::SameLine();
  ImGui::BeginDisabled(!all_done);
  if (ImGui::Button("Finish")) ui.status = session.calibration_finish();
  ImGui::EndDisabled();
  ImGui::SameLine();
  ImGui::BeginDisabled(!running);
  if (ImGui::Button("Cancel")) ui.status = session.calibration_cancel();
  ImGui::EndDisabled();
  ImGui::SameLine();
  ImGui::BeginDisabled(running || !session.is_open());
  if (ImGui::Button("Save")) ui.status = session.calibration_save();
  ImGui::EndDisabled();
  ImGui::SameLine();
  // Re-centre: the heading again from one still second (face forward, arms hanging).
  ImGui::BeginDisabled(session.recentering() || !session.is_open());
  if (ImGui::Button("Re-centre")) ui.status = session.recenter_start();
  ImGui::EndDisabled();
  if (ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled)) {
    ImGui::SetTooltip("face forward, arms hanging, palms to the thighs, still for 1 s");
  }
  if (std::string done = session.recenter_take_result(); !done.empty()) ui.status = done;
  ImGui::SameLine();
  if (const gk_calibration_report *r = session.last_report()) {
    ImGui::TextColored(r->ok != 0 ? kGood : kBad, "last: %s %s",
                       r->kind == GK_CALIBRATION_POSE      ? "pose"
                       : r->kind == GK_CALIBRATION_SENSORS ? "sensors"
                                                           : "gyro bias",
                       r->ok != 0 ? "applied" : "refused");
    if (r->ok == 0 && ImGui::IsItemHovered()) ImGui::SetTooltip("%s", r->message);
  } else {
    ImGui::TextColored(kDim, "no calibration finished yet");
  }
  if (running) {
    ImGui::PushStyleColor(ImGuiCol_Text, kWarn);
    for (const KindEntry &k : kKinds) {
      if (session.side(GK_SIDE_LEFT).calibration.kind == k.kind ||
          session.side(GK_SIDE_RIGHT).calibration.kind == k.kind) {
        ImGui::TextWrapped("%s", k.instructions);
        break;
      }
    }
    ImGui::PopStyleColor();
  }

  ImGui::Text("colours:");
  ImGui::SameLine();
  colour_key(GK_SIDE_LEFT);
  ImGui::SameLine();
  colour_key(GK_SIDE_RIGHT);
  ImGui::SameLine();
  ImGui::Text("  follow (F):");
  ImGui::SameLine();
  int follow = static_cast<int>(ui.follow);
  ImGui::RadioButton("off", &follow, static_cast<int>(Follow::kNone));
  ImGui::SameLine();
  ImGui::RadioButton("left hand", &follow, static_cast<int>(Follow::kLeft));
  ImGui::SameLine();
  ImGui::RadioButton("right hand", &follow, static_cast<int>(Follow::kRight));
  ui.follow = static_cast<Follow>(follow);

  ImGui::Checkbox("joint axes", &ui.scene.axes);
  ImGui::SameLine();
  ImGui::Checkbox("traces", &ui.scene.traces);
  ImGui::SameLine();
  ImGui::Checkbox("body", &ui.scene.body);
  ImGui::SameLine();
  ImGui::Checkbox("grid", &ui.scene.grid);
  ImGui::SameLine();
  if (ImGui::Button("Reset view")) ui.reset_camera = true;
  ImGui::SameLine();
  ImGui::TextColored(kDim, "render %.2f ms", ui.frame_ms);
  ImGui::TextWrapped("%s", ui.status.c_str());
  ImGui::End();
}

}  // namespace

const char *follow_name(Follow f) {
  switch (f) {
    case Follow::kLeft:
      return "left";
    case Follow::kRight:
      return "right";
    default:
      return "none";
  }
}

int panel_x(const UiState &ui, gk_side side, int width) {
  const bool on_right = (side == GK_SIDE_LEFT) == ui.left_panel_right;
  return on_right ? width - kSidePanelWidth : 0;
}

Rect view_rect(int width, int height) {
  Rect r;
  r.x = kSidePanelWidth;
  r.y = 0;
  r.width = std::max(1, width - 2 * kSidePanelWidth);
  r.height = std::max(1, height - kBarHeight);
  return r;
}

void draw_ui(Session &session, UiState &ui, int width, int height) {
  const auto h = static_cast<float>(height);
  for (gk_side side : {GK_SIDE_LEFT, GK_SIDE_RIGHT}) {
    const int x = panel_x(ui, side, width);
    draw_side(session.side(side), side, static_cast<float>(x), h, x > 0);
  }
  const Rect view = view_rect(width, height);
  draw_bar(session, ui, {view.x, view.height, view.width, height - view.height});
}

}  // namespace gk::viewer
