#include "app/viewer/viewer_ui.h"

#include <GLFW/glfw3.h>
#include <imgui.h>
#include <vtkCamera.h>
#include <vtkRenderer.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>

#include "app/viewer/layout.h"
#include "app/viewer/method_tables.h"
#include "app/viewer/metrics_table.h"
#include "app/viewer/palette.h"
#include "app/viewer/scene_layers.h"
#include "app/viewer/time_plot.h"
#include "app/viewer/viewer_state.h"
#include "app/viewer/vtk_view.h"
#include "plots/figures.h"
#include "viz/scenes.h"
#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "viz/image.h"
#include "pipeline/geometry/angles.h"

namespace lidarloc::viewer {
namespace {

// The keys of the shortcuts (GLFW codes); digit keys 1-9 choose the method that places
// the scan.
enum class Modifier { Any, Shift, NoShift, Ctrl };
struct KeyBinding {
  int key;
  Modifier modifier;
  ViewerCommand command;
};
constexpr KeyBinding kKeyBindings[] = {
    {GLFW_KEY_SPACE, Modifier::Any, ViewerCommand::TogglePlay},
    {GLFW_KEY_RIGHT, Modifier::NoShift, ViewerCommand::StepForward},
    {GLFW_KEY_RIGHT, Modifier::Shift, ViewerCommand::LongStepForward},
    {GLFW_KEY_LEFT, Modifier::NoShift, ViewerCommand::StepBack},
    {GLFW_KEY_LEFT, Modifier::Shift, ViewerCommand::LongStepBack},
    {GLFW_KEY_HOME, Modifier::Any, ViewerCommand::FirstFrame},
    {GLFW_KEY_END, Modifier::Any, ViewerCommand::LastFrame},
    {GLFW_KEY_EQUAL, Modifier::Any, ViewerCommand::Faster},
    {GLFW_KEY_KP_ADD, Modifier::Any, ViewerCommand::Faster},
    {GLFW_KEY_MINUS, Modifier::Any, ViewerCommand::Slower},
    {GLFW_KEY_KP_SUBTRACT, Modifier::Any, ViewerCommand::Slower},
    {GLFW_KEY_B, Modifier::Any, ViewerCommand::BirdsEyeCamera},
    {GLFW_KEY_F, Modifier::Any, ViewerCommand::FollowCamera},
    {GLFW_KEY_C, Modifier::Any, ViewerCommand::FreeCamera},
    {GLFW_KEY_R, Modifier::Any, ViewerCommand::ResetCameras},
    {GLFW_KEY_M, Modifier::Any, ViewerCommand::ToggleMap},
    {GLFW_KEY_X, Modifier::Any, ViewerCommand::SwapViews},
    {GLFW_KEY_K, Modifier::Any, ViewerCommand::CycleColoring},
    {GLFW_KEY_P, Modifier::Any, ViewerCommand::SaveView},
    {GLFW_KEY_H, Modifier::Any, ViewerCommand::ToggleHelp},
    {GLFW_KEY_F1, Modifier::Any, ViewerCommand::ToggleHelp},
    {GLFW_KEY_Q, Modifier::Ctrl, ViewerCommand::Quit},
};

// Sizes in pixels: the colour swatches of the method list and the legend, the play
// button, the speed box, the room the frame slider leaves for the time and id after it.
constexpr float kSwatch = 14.f, kLegendSwatch = 12.f;
constexpr float kPlayButtonWidth = 56.f, kSpeedWidth = 70.f, kFrameInfoWidth = 190.f;
constexpr int kPlotColumns = 4;
// A caption's place from a view's top left corner.
const ImVec2 kCaptionInset(6, 4);
// Scans the cache keeps (playback reads one ahead; the pair view needs two).
constexpr std::size_t kScanCacheSize = 24;

// The time plots sit on a dark panel, where the reference's near-black would vanish.
constexpr viz::Color kPlotReference{0.92f, 0.92f, 0.92f};
constexpr const char* kShortcuts =
    "Space      play / pause\n"
    "Left/Right step one frame (Shift: ten)\n"
    "Home/End   first / last frame\n"
    "+ / -      playback speed\n"
    "1..9       method placing the scan\n"
    "B / F / C  bird's-eye / follow / free camera\n"
    "R          reset the cameras\n"
    "K          cycle the point colouring\n"
    "M          map on / off\n"
    "X          swap the 3D view and the pair view (enlarge the pair)\n"
    "P          save the 3D view as PNG\n"
    "H, F1      this help\n"
    "Ctrl+Q     quit\n"
    "Mouse in a 3D view: left drag orbit,\n"
    "Shift+left or middle drag pan,\n"
    "wheel or right drag zoom";

TrajectorySeries seriesOf(const std::vector<Pose>& poses, const std::vector<Pose>& reference) {
  TrajectorySeries s;
  double unwrap[3] = {0, 0, 0};
  double previous[3] = {0, 0, 0};
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Vector3d t = poses[i].translation();
    s.x.push_back(t.x());
    s.y.push_back(t.y());
    s.z.push_back(t.z());
    const RollPitchYaw rpy = rpyFromRotation(poses[i].rotation());
    const double angles[3] = {rpy.roll, rpy.pitch, rpy.yaw};
    for (int k = 0; k < 3; ++k) {
      if (i > 0)
        unwrap[k] += wrapAngle(angles[k] - previous[k]);
      else
        unwrap[k] = angles[k];
      previous[k] = angles[k];
    }
    s.roll.push_back(unwrap[0] * kDegreesPerRadian);
    s.pitch.push_back(unwrap[1] * kDegreesPerRadian);
    s.yaw.push_back(unwrap[2] * kDegreesPerRadian);
    s.error.push_back(i < reference.size() ? (t - reference[i].translation()).norm() : std::nan(""));
  }
  // Unwrapped angles start on the reference's branch (yaw 180 and -180 are one).
  if (!poses.empty() && !reference.empty()) {
    const RollPitchYaw first = rpyFromRotation(reference.front().rotation());
    const double reference_start[3] = {first.roll * kDegreesPerRadian, first.pitch * kDegreesPerRadian,
                                       first.yaw * kDegreesPerRadian};
    std::vector<double>* angles[3] = {&s.roll, &s.pitch, &s.yaw};
    for (int k = 0; k < 3; ++k) {
      const double turns = std::round((reference_start[k] - angles[k]->front()) / 360.0);
      for (double& v : *angles[k]) v += turns * 360.0;
    }
  }
  return s;
}

ImVec4 imColor(viz::Color c) { return ImVec4(c.r, c.g, c.b, 1.f); }

// Dark text on a translucent white box: readable over any points.
void caption(ImVec2 at, const char* text) {
  ImDrawList* draw = ImGui::GetWindowDrawList();
  const ImVec2 size = ImGui::CalcTextSize(text);
  draw->AddRectFilled(at, ImVec2(at.x + size.x + 6, at.y + size.y + 4), IM_COL32(255, 255, 255, 210), 3.f);
  draw->AddText(ImVec2(at.x + 3, at.y + 2), IM_COL32(20, 20, 20, 255), text);
}

}  // namespace

ViewerUi::ViewerUi(ViewerData data, const ViewerOptions& options, std::function<void()> make_current,
                   std::function<bool()> is_current)
    : s_(std::make_unique<State>(std::move(data), options)) {
  State& s = *s_;
  s.make_current = make_current;
  s.main_view = std::make_unique<VtkView>(make_current, is_current);
  s.pair_view = std::make_unique<VtkView>(make_current, is_current);
  vtkRenderer* main = s.main_view->addRenderer(0, 0, 1, 1);
  // Opaque: ImGui blends the view's texture by its alpha.
  main->SetBackground(kViewBackground[0], kViewBackground[1], kViewBackground[2]);
  main->SetBackgroundAlpha(1.0);

  auto pathPanel = [](const std::vector<Pose>& poses, viz::Color color, float width) {
    viz::ScenePanel panel;
    viz::PolylineLayer line{{}, color, width};
    for (const Pose& p : poses) line.points.push_back(p.translation());
    panel.polylines.push_back(std::move(line));
    return panel;
  };
  s.map_layer = std::make_unique<SceneLayer>(main);
  s.playing_map_layer = std::make_unique<SceneLayer>(main);
  s.scan_layer = std::make_unique<SceneLayer>(main);
  s.reference_path = std::make_unique<SceneLayer>(main);
  s.reference_marker = std::make_unique<SceneLayer>(main);
  if (s.data.hasReference()) s.reference_path->set(pathPanel(s.data.reference, referenceColor(), 3.f));
  for (std::size_t m = 0; m < s.data.methods.size(); ++m) {
    s.method_paths.push_back(std::make_unique<SceneLayer>(main));
    s.method_markers.push_back(std::make_unique<SceneLayer>(main));
    viz::ScenePanel path = pathPanel(s.data.methods[m].poses, methodColor(m), 2.5f);
    // A slam run's loop closures: thin lines between the poses each one joins.
    for (const auto& [query, match] : s.data.methods[m].loop_closures)
      path.polylines.push_back(
          {{s.data.methods[m].poses[query].translation(), s.data.methods[m].poses[match].translation()},
           methodColor(m),
           1.2f});
    s.method_paths[m]->set(path);
    s.method_series.push_back(seriesOf(s.data.methods[m].poses, s.data.reference));
    if (s.data.methods[m].name == options.method) s.model.choose(m);
  }
  if (!options.method.empty() && s.hasMethods() && s.data.methods[s.model.chosen()].name != options.method)
    throw InputError(options.results, "has no results of method '" + options.method + "'");
  s.metrics = metricsTable(s.data);
  // The evaluation's per-frame ATE replaces the raw position difference where it exists.
  for (std::size_t m = 0; m < s.data.ate_errors.size() && m < s.method_series.size(); ++m)
    s.method_series[m].error = s.data.ate_errors[m], s.error_title = "ATE [m] (eval. alignment)";
  s.reference_series = seriesOf(s.data.reference, s.data.reference);
  for (double t : s.data.timestamps) s.plot_times.push_back(t - s.data.timestamps.front());

  ViewerModel& model = s.model;
  if (options.coloring == "height")
    model.setColoring(PointColoring::Height);
  else if (options.coloring == "intensity")
    model.setColoring(PointColoring::Intensity);
  else if (options.coloring == "scan")
    model.setColoring(PointColoring::Scan);
  else
    throw Error("--color must be height, intensity or scan, not '" + options.coloring + "'");
  model.display.scan_own_color = !options.scan_like_map;
  model.display.views_swapped = options.swap_views;
  if (options.camera == "free")
    model.setCameraMode(CameraMode::Free);
  else if (options.camera == "birdseye")
    model.setCameraMode(CameraMode::BirdsEye);
  else if (options.camera == "follow")
    model.setCameraMode(CameraMode::Follow);
  else
    throw Error("--camera must be free, birdseye or follow, not '" + options.camera + "'");
  model.display.point_size = options.point_size;
  if (options.frame) {
    if (*options.frame >= s.frames())
      throw Error("--frame " + std::to_string(*options.frame) + " is past the last frame (" +
                  std::to_string(s.frames() - 1) + ")");
    model.jumpTo(*options.frame);
  }
  model.setPlaying(options.play);
  s.listMapSources();
  if (s.data.hasScans()) s.scans = std::make_unique<ScanCache>(*s.data.recording, kScanCacheSize);
  s.startMap();
}

ViewerUi::~ViewerUi() {
  // VTK releases its GL objects on destruction: the context must be current then.
  s_->make_current();
}

bool ViewerUi::quitRequested() const { return s_->model.quitRequested(); }
void ViewerUi::keyPressed(const KeyPress& key) { s_->key_presses.push_back(key); }
bool ViewerUi::settled() const { return (!s_->map || s_->map->finished()) && !s_->model.playing(); }
std::size_t ViewerUi::currentFrame() const { return s_->current(); }
bool ViewerUi::animating() const { return s_->model.playing() || (s_->map && !s_->map->finished()); }

std::string ViewerUi::mapSummary() const {
  if (!s_->map) return "no map";
  const std::size_t points = s_->map_cloud ? s_->map_cloud->points.size() : std::size_t{0};
  char text[160];
  if (s_->showsPriorMap())
    std::snprintf(text, sizeof text, "%s, %zu points near the path, loaded in %.2f s%s",
                  s_->map_sources[s_->map_source].label.c_str(), points, s_->map->buildSeconds(),
                  s_->map->capped() ? " (capped)" : "");
  else
    std::snprintf(text, sizeof text, "map of %zu/%zu scans, %zu points, built in %.2f s%s", s_->map->framesDone(),
                  s_->map->framesTotal(), points, s_->map->buildSeconds(), s_->map->capped() ? " (capped)" : "");
  return text;
}

OutputPolicy viewerOutputPolicy(const ViewerOptions& options) {
  OutputPolicy policy{"view", {}, options.force};
  for (const fs::path& input : {options.results, options.recording, options.metrics, options.prior_map})
    if (!input.empty()) policy.inputs.push_back(input);
  return policy;
}

void writeViewerPng(const fs::path& path, const std::string& png, const ViewerOptions& options) {
  checkOutputFile(path, viewerOutputPolicy(options), viz::isLidarlocPng);
  writeFileAtomically(path, png);
}

void ViewerUi::savePair(const fs::path& path) {
  writeViewerPng(path, viz::encodePng(s_->pair_view->readImage()), s_->options);
}

void ViewerUi::saveView(const fs::path& path) {
  writeViewerPng(path, viz::encodePng(s_->main_view->readImage()), s_->options);
}

namespace {

using State = ViewerUi::State;

constexpr ImGuiWindowFlags kFixedWindow = ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize |
                                          ImGuiWindowFlags_NoCollapse | ImGuiWindowFlags_NoSavedSettings;

void placeNextWindow(const Rect& r) {
  ImGui::SetNextWindowPos(ImVec2(static_cast<float>(r.x), static_cast<float>(r.y)));
  ImGui::SetNextWindowSize(ImVec2(static_cast<float>(r.width), static_cast<float>(r.height)));
}

void swatch(const char* id, viz::Color color, float size) {
  ImGui::ColorButton(id, imColor(color), ImGuiColorEditFlags_NoTooltip, ImVec2(size, size));
  ImGui::SameLine();
}

std::optional<ViewerCommand> commandOf(const KeyPress& k) {
  for (const KeyBinding& b : kKeyBindings) {
    if (b.key != k.key) continue;
    if ((b.modifier == Modifier::Shift && !k.shift) || (b.modifier == Modifier::NoShift && k.shift) ||
        (b.modifier == Modifier::Ctrl && !k.ctrl))
      continue;
    return b.command;
  }
  return std::nullopt;
}

// The keys pressed since the last frame, in the order pressed (none while typing in a
// field).
void applyKeys(State& s, bool typing) {
  std::vector<KeyPress> keys;
  keys.swap(s.key_presses);
  if (typing) return;
  for (const KeyPress& k : keys) {
    if (const auto command = commandOf(k))
      s.model.apply(*command);
    else if (k.key >= GLFW_KEY_1 && k.key <= GLFW_KEY_9)
      s.model.choose(static_cast<std::size_t>(k.key - GLFW_KEY_1));
  }
}

void advancePlayback(State& s, double dt) {
  if (const auto ahead = s.model.advance(dt))
    if (s.scans) s.scans->prefetch(*ahead);
}

void dataSection(const State& s) {
  if (!ImGui::CollapsingHeader("Data", ImGuiTreeNodeFlags_DefaultOpen)) return;
  if (!s.options.results.empty()) ImGui::TextWrapped("results: %s", s.options.results.string().c_str());
  if (s.data.recording)
    ImGui::TextWrapped("recording: %s (%s, %zu frames)", s.data.recording->root().string().c_str(),
                       layoutName(s.data.recording->layout()), s.data.recording->size());
  else
    ImGui::TextDisabled("no recording: trajectories only (--gt RECORDING)");
  if (!s.data.hasReference()) ImGui::TextDisabled("no ground truth");
}

void methodsSection(State& s) {
  if (!ImGui::CollapsingHeader("Methods", ImGuiTreeNodeFlags_DefaultOpen)) return;
  ViewerModel& model = s.model;
  if (s.data.hasReference()) {
    swatch("##ref", referenceColor(), kSwatch);
    bool visible = model.referenceVisible();
    if (ImGui::Checkbox("reference (ground truth)", &visible)) model.setReferenceVisible(visible);
  }
  for (std::size_t m = 0; m < s.data.methods.size(); ++m) {
    ImGui::PushID(static_cast<int>(m));
    swatch("##c", methodColor(m), kSwatch);
    bool visible = model.methodVisible(m);
    if (ImGui::Checkbox("##v", &visible)) model.setMethodVisible(m, visible);
    ImGui::SameLine();
    if (ImGui::RadioButton(s.data.methods[m].name.c_str(), model.chosen() == m)) model.choose(m);
    ImGui::PopID();
  }
  if (s.hasMethods())
    ImGui::TextDisabled("checkbox: shown; dot: places the scan (keys 1-9)");
  else
    ImGui::TextDisabled("no method results (give a `lidarloc run` folder)");
}

void mapControls(State& s) {
  const float done = s.map->framesTotal() ? static_cast<float>(s.map->framesDone()) / s.map->framesTotal() : 1.f;
  const std::size_t points = s.map_cloud ? s.map_cloud->points.size() : std::size_t{0};
  char overlay[96];
  if (s.showsPriorMap())
    std::snprintf(overlay, sizeof overlay, s.map->finished() ? "prior map: %zu points" : "loading the prior map",
                  points);
  else
    std::snprintf(overlay, sizeof overlay, "map: %zu/%zu scans, %zu points", s.map->framesDone(), s.map->framesTotal(),
                  points);
  ImGui::ProgressBar(done, ImVec2(-1, 0), overlay);
  if (s.map->capped()) ImGui::TextDisabled("map capped at %zu points", s.options.map.max_points);
  if (!s.map->error().empty()) ImGui::TextColored(ImVec4(1, 0.4f, 0.4f, 1), "%s", s.map->error().c_str());
  if (s.map_sources.size() > 1 && ImGui::BeginCombo("map from", s.map_sources[s.map_source].label.c_str())) {
    for (std::size_t i = 0; i < s.map_sources.size(); ++i)
      if (ImGui::Selectable(s.map_sources[i].label.c_str(), i == s.map_source) && i != s.map_source) {
        s.map_source = i;
        s.startMap();
      }
    ImGui::EndCombo();
  }
  if (s.showsPriorMap())
    ImGui::TextDisabled("within %.0f m of the path, voxel %.2f m", kPriorMapViewRadius, s.options.map.voxel_size);
  else
    ImGui::TextDisabled("map voxel %.2f m, every %zu-th scan at most", s.options.map.voxel_size,
                        std::max<std::size_t>(1, s.frames() / std::max<std::size_t>(1, s.options.map.max_frames)));
}

void displaySection(State& s) {
  if (!ImGui::CollapsingHeader("Display", ImGuiTreeNodeFlags_DefaultOpen)) return;
  DisplaySettings& display = s.model.display;
  int coloring = static_cast<int>(display.coloring);
  if (ImGui::Combo("colour by", &coloring, kColoringNames, kColoringCount))
    s.model.setColoring(static_cast<PointColoring>(coloring));
  ImGui::SliderFloat("point size", &display.point_size, 1.f, 8.f, "%.1f px");
  ImGui::Checkbox("map (M)", &display.show_map);
  ImGui::SameLine();
  ImGui::Checkbox("scan", &display.show_scan);
  ImGui::SameLine();
  if (ImGui::Checkbox("in its colour", &display.scan_own_color)) s.model.rebuild.scene = true;
  if (s.map) mapControls(s);
}

void cameraSection(State& s) {
  if (!ImGui::CollapsingHeader("Camera", ImGuiTreeNodeFlags_DefaultOpen)) return;
  ViewerModel& model = s.model;
  if (ImGui::RadioButton("bird's-eye (B)", model.cameraMode() == CameraMode::BirdsEye))
    model.apply(ViewerCommand::BirdsEyeCamera);
  ImGui::SameLine();
  if (ImGui::RadioButton("follow (F)", model.cameraMode() == CameraMode::Follow))
    model.apply(ViewerCommand::FollowCamera);
  ImGui::SameLine();
  if (ImGui::RadioButton("free (C)", model.cameraMode() == CameraMode::Free)) model.apply(ViewerCommand::FreeCamera);
  if (ImGui::Button("reset (R)")) model.apply(ViewerCommand::ResetCameras);
  ImGui::SameLine();
  if (ImGui::Button(model.display.views_swapped ? "3D view large (X)" : "pair view large (X)"))
    model.apply(ViewerCommand::SwapViews);
  ImGui::SameLine();
  if (ImGui::Button("save PNG (P)")) model.apply(ViewerCommand::SaveView);
  if (!s.status.empty()) ImGui::TextWrapped("%s", s.status.c_str());
}

void controlsWindow(State& s, const Layout& layout) {
  placeNextWindow(layout.controls);
  ImGui::Begin("lidarloc view", nullptr, kFixedWindow);
  dataSection(s);
  methodsSection(s);
  displaySection(s);
  cameraSection(s);
  if (s.hasMethods() && ImGui::CollapsingHeader("Registration of this frame", ImGuiTreeNodeFlags_DefaultOpen))
    frameReportTable(s.data.methods, s.current());
  if (s.hasMethods() && ImGui::CollapsingHeader("Metrics", ImGuiTreeNodeFlags_DefaultOpen)) metricsTableView(s.metrics);
  if (ImGui::CollapsingHeader("Keyboard shortcuts (H)")) ImGui::TextUnformatted(kShortcuts);
  ImGui::End();
}

// A window showing a VTK view: before_render(w, h) sets it up for the window's size, the
// mouse over the image drives VTK's camera (a drag keeps it until released), and
// overlay(origin, w, h) draws over it.
template <typename BeforeRender, typename Overlay>
void vtkViewWindow(const char* title, VtkView& view, const Rect& rect, BeforeRender&& before_render,
                   Overlay&& overlay) {
  const ImGuiIO& io = ImGui::GetIO();
  placeNextWindow(rect);
  ImGui::Begin(title, nullptr, kFixedWindow | ImGuiWindowFlags_NoScrollbar | ImGuiWindowFlags_NoScrollWithMouse);
  const ImVec2 avail = ImGui::GetContentRegionAvail();
  const int w = std::max(16, static_cast<int>(avail.x)), h = std::max(16, static_cast<int>(avail.y));
  before_render(w, h);
  view.render(w, h);
  const ImVec2 origin = ImGui::GetCursorScreenPos();
  ImGui::Image(reinterpret_cast<ImTextureID>(view.texture()), ImVec2(static_cast<float>(w), static_cast<float>(h)),
               ImVec2(0, 1), ImVec2(1, 0));
  const bool hovered = ImGui::IsItemHovered();
  const int mx = static_cast<int>(io.MousePos.x - origin.x), my = static_cast<int>(io.MousePos.y - origin.y);
  const VtkView::Button buttons[3] = {VtkView::Button::Left, VtkView::Button::Right, VtkView::Button::Middle};
  for (int b = 0; b < 3; ++b) {
    if (hovered && ImGui::IsMouseClicked(b)) view.mouseButton(buttons[b], true, mx, my, io.KeyCtrl, io.KeyShift);
    if (ImGui::IsMouseReleased(b)) view.mouseButton(buttons[b], false, mx, my, io.KeyCtrl, io.KeyShift);
  }
  if (hovered || ImGui::IsMouseDown(0) || ImGui::IsMouseDown(1) || ImGui::IsMouseDown(2))
    if (io.MouseDelta.x != 0 || io.MouseDelta.y != 0) view.mouseMove(mx, my, io.KeyCtrl, io.KeyShift);
  if (hovered && io.MouseWheel != 0) view.mouseWheel(io.MouseWheel, mx, my);
  overlay(origin, w, h);
  ImGui::End();
}

void mainViewWindow(State& s, const Rect& rect) {
  vtkViewWindow(
      "3D view", *s.main_view, rect, [&](int w, int h) { s.applyMainCamera(static_cast<double>(w) / h); },
      [&](ImVec2 origin, int, int) {
        char text[160];
        std::snprintf(text, sizeof text, "frame %zu/%zu   camera: %s   scan placed by: %s", s.current(), s.frames() - 1,
                      kCameraModeNames[static_cast<int>(s.model.cameraMode())], s.placedBy());
        caption(ImVec2(origin.x + kCaptionInset.x, origin.y + kCaptionInset.y), text);
      });
}

void pairViewWindow(State& s, const Rect& rect) {
  vtkViewWindow(
      "Pair alignment", *s.pair_view, rect, [&](int w, int h) { s.applyPairCamera(w, h); },
      [&](ImVec2 origin, int, int h) {
        if (s.current() == 0 || !s.hasPairPoses() || !s.data.hasScans()) {
          caption(ImVec2(origin.x + kCaptionInset.x, origin.y + kCaptionInset.y),
                  !s.data.hasScans()  ? "no scans (--gt RECORDING)"
                  : !s.hasPairPoses() ? "no poses to align the pair with"
                                      : "no pair at the first frame");
          return;
        }
        // Between the before and after panels.
        ImGui::GetWindowDrawList()->AddLine(ImVec2(origin.x, origin.y + h / 2.f),
                                            ImVec2(origin.x + 4000, origin.y + h / 2.f), IM_COL32(160, 160, 160, 255));
      });
}

void playbackControls(State& s) {
  ViewerModel& model = s.model;
  if (ImGui::Button("|<")) model.apply(ViewerCommand::FirstFrame);
  ImGui::SameLine();
  if (ImGui::Button("<")) model.apply(ViewerCommand::StepBack);
  ImGui::SameLine();
  if (ImGui::Button(model.playing() ? "pause" : "play ", ImVec2(kPlayButtonWidth, 0)))
    model.apply(ViewerCommand::TogglePlay);
  ImGui::SameLine();
  if (ImGui::Button(">")) model.apply(ViewerCommand::StepForward);
  ImGui::SameLine();
  if (ImGui::Button(">|")) model.apply(ViewerCommand::LastFrame);
  ImGui::SameLine();
  ImGui::SetNextItemWidth(kSpeedWidth);
  int speed = model.speedIndex();
  if (ImGui::Combo("speed", &speed, kPlaybackSpeedNames, kPlaybackSpeedCount)) model.setSpeedIndex(speed);
  ImGui::SameLine();
  int frame = static_cast<int>(s.current());
  ImGui::SetNextItemWidth(ImGui::GetContentRegionAvail().x - kFrameInfoWidth);
  if (ImGui::SliderInt("##frame", &frame, 0, static_cast<int>(s.frames()) - 1, "frame %d"))
    model.seek(static_cast<std::size_t>(frame));
  ImGui::SameLine();
  ImGui::Text("t = %.2f s  id %lld", s.plot_times[s.current()],
              static_cast<long long>(s.data.recording ? s.data.recording->info(s.current()).id
                                                      : static_cast<std::int64_t>(s.current())));
}

void timePlots(State& s) {
  struct PlotDef {
    const char* title;
    std::vector<double> TrajectorySeries::*member;
  };
  const PlotDef plots[] = {{"x [m]", &TrajectorySeries::x},         {"y [m]", &TrajectorySeries::y},
                           {"z [m]", &TrajectorySeries::z},         {s.error_title.c_str(), &TrajectorySeries::error},
                           {"roll [deg]", &TrajectorySeries::roll}, {"pitch [deg]", &TrajectorySeries::pitch},
                           {"yaw [deg]", &TrajectorySeries::yaw}};
  const float spacing = ImGui::GetStyle().ItemSpacing.x;
  const float plot_w = (ImGui::GetContentRegionAvail().x - spacing * (kPlotColumns - 1)) / kPlotColumns;
  const float plot_h = (ImGui::GetContentRegionAvail().y - ImGui::GetStyle().ItemSpacing.y) / 2;
  int index = 0;
  for (const PlotDef& plot : plots) {
    std::vector<PlotSeries> series;
    const bool is_error = plot.member == &TrajectorySeries::error;
    if (s.data.hasReference() && s.model.referenceVisible() && !is_error)
      series.push_back({&(s.reference_series.*plot.member), kPlotReference.r, kPlotReference.g, kPlotReference.b});
    for (std::size_t m = 0; m < s.data.methods.size(); ++m)
      if (s.model.methodVisible(m)) {
        const viz::Color c = methodColor(m);
        series.push_back({&(s.method_series[m].*plot.member), c.r, c.g, c.b});
      }
    if (index % kPlotColumns) ImGui::SameLine();
    if (auto picked = timePlot(plot.title, plot.title, s.plot_times, series, s.plot_times[s.current()], plot_w, plot_h,
                               is_error)) {
      const auto it = std::lower_bound(s.plot_times.begin(), s.plot_times.end(), *picked);
      s.model.seek(static_cast<std::size_t>(it - s.plot_times.begin()));
    }
    ++index;
  }
  ImGui::SameLine();
  ImGui::BeginChild("legend", ImVec2(plot_w, plot_h));
  if (s.data.hasReference()) {
    swatch("##lr", kPlotReference, kLegendSwatch);
    ImGui::TextUnformatted("reference");
  }
  for (std::size_t m = 0; m < s.data.methods.size(); ++m) {
    ImGui::PushID(static_cast<int>(m));
    swatch("##l", methodColor(m), kLegendSwatch);
    ImGui::TextUnformatted(s.data.methods[m].name.c_str());
    ImGui::PopID();
  }
  ImGui::TextDisabled("click or drag a plot to seek");
  ImGui::EndChild();
}

void timelineWindow(State& s, const Layout& layout) {
  placeNextWindow(layout.timeline);
  ImGui::Begin("Timeline", nullptr, kFixedWindow | ImGuiWindowFlags_NoScrollbar);
  playbackControls(s);
  timePlots(s);
  ImGui::End();
}

void helpWindow(State& s, int window_width, int window_height) {
  if (!s.model.display.show_help) return;
  ImGui::SetNextWindowPos(ImVec2(window_width / 2.f, window_height / 3.f), ImGuiCond_Appearing, ImVec2(0.5f, 0.5f));
  ImGui::Begin("Help", &s.model.display.show_help,
               ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoSavedSettings);
  ImGui::TextUnformatted(kShortcuts);
  ImGui::End();
}

}  // namespace

void ViewerUi::frame(int window_width, int window_height) {
  State& s = *s_;
  const auto now = std::chrono::steady_clock::now();
  const double dt = std::chrono::duration<double>(now - s.last_tick).count();
  s.last_tick = now;

  applyKeys(s, ImGui::GetIO().WantTextInput);
  advancePlayback(s, dt);
  s.pollMap();
  const Layout layout = layoutFor(window_width, window_height);
  controlsWindow(s, layout);

  s.updateMapLayer();
  s.updateScene();
  ImGui::PushStyleVar(ImGuiStyleVar_WindowPadding, ImVec2(0, 0));
  const bool swapped = s.model.display.views_swapped;
  mainViewWindow(s, swapped ? layout.pair : layout.view);
  // The 3D view as just rendered.
  if (s.model.takeSaveRequest()) {
    const fs::path path = s.defaultSavePath();
    try {
      saveView(path);
      s.status = "saved " + path.string();
    } catch (const Error& e) {
      s.status = e.what();
    }
  }
  pairViewWindow(s, swapped ? layout.view : layout.pair);
  ImGui::PopStyleVar();

  timelineWindow(s, layout);
  helpWindow(s, window_width, window_height);
}

}  // namespace lidarloc::viewer
