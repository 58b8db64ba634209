#pragma once
// What the viewer shows and how it answers input, free of GL, VTK and ImGui: the frame,
// playback, which trajectories are shown and which one places the scan, the display
// settings, and what must be rebuilt before the next frame is drawn. The window
// (viewer_ui.cpp) turns keys and widgets into its calls; viewer_state.cpp draws from it.
#include <cstddef>
#include <optional>
#include <vector>

#include "app/viewer/palette.h"

namespace lidarloc::viewer {

enum class CameraMode { Free, BirdsEye, Follow };
inline constexpr const char* kCameraModeNames[] = {"free", "bird's-eye", "follow"};

// Playback speeds, in multiples of the recording's own time.
inline constexpr float kPlaybackSpeeds[] = {0.25f, 0.5f, 1.f, 2.f, 4.f, 8.f};
inline constexpr const char* kPlaybackSpeedNames[] = {"0.25x", "0.5x", "1x", "2x", "4x", "8x"};
inline constexpr int kPlaybackSpeedCount = 6;
inline constexpr int kRealTimeSpeed = 2;  // 1x
// Frames that a step with Shift moves.
inline constexpr std::size_t kLongStep = 10;
inline constexpr const char* kColoringNames[] = {"height", "intensity", "scan"};
inline constexpr int kColoringCount = 3;

// What a key or a button asks for.
enum class ViewerCommand {
  TogglePlay,
  StepForward,
  StepBack,
  LongStepForward,
  LongStepBack,
  FirstFrame,
  LastFrame,
  Faster,
  Slower,
  BirdsEyeCamera,
  FollowCamera,
  FreeCamera,
  ResetCameras,
  ToggleMap,
  SwapViews,
  CycleColoring,
  SaveView,
  ToggleHelp,
  Quit,
};

// Set where something a view draws has changed; the view clears it once rebuilt.
struct Rebuild {
  bool scene = true;        // the scan, the paths and the markers of the 3D view
  bool map_colors = true;   // the map's colours
  bool pair = true;         // the pair view's scans
  bool main_camera = true;  // the 3D view's camera, placed again for its mode
  bool pair_camera = true;  // the pair view's camera
};

// What widgets edit in place.
struct DisplaySettings {
  PointColoring coloring = PointColoring::Height;
  bool scan_own_color = true;  // the current scan in its method's colour stands out from the map
  float point_size = 2.f;
  bool show_map = true;
  bool show_scan = true;
  bool views_swapped = false;  // the pair view large, the 3D view small
  bool show_help = false;
};

class ViewerModel {
 public:
  // timestamps: the frames' times [s], at least one; methods: how many method results.
  ViewerModel(std::vector<double> timestamps, std::size_t methods);

  std::size_t frames() const { return timestamps_.size(); }
  std::size_t current() const { return current_; }
  // Shows the frame (clamped to the last); playing, playback goes on from its time.
  void jumpTo(std::size_t index);
  // The user picked a frame (a step, the slider, a plot): playback stops there.
  void seek(std::size_t index);

  bool playing() const { return playing_; }
  // Starts playing from the current frame's time, or stops.
  void setPlaying(bool playing);
  int speedIndex() const { return speed_index_; }
  void setSpeedIndex(int index);  // clamped to the speeds there are
  // Moves playback on by dt seconds of wall time at the speed: to the last frame whose
  // time has come, stopping at the last frame. Returns the frame to read ahead while
  // playback goes on.
  std::optional<std::size_t> advance(double dt);

  // The method that places the scan (by its position in the run).
  std::size_t chosen() const { return chosen_; }
  void choose(std::size_t method);  // ignored past the last method
  bool methodVisible(std::size_t method) const { return method_visible_.at(method); }
  void setMethodVisible(std::size_t method, bool visible);
  bool referenceVisible() const { return reference_visible_; }
  void setReferenceVisible(bool visible);

  CameraMode cameraMode() const { return camera_mode_; }
  void setCameraMode(CameraMode mode);
  void setColoring(PointColoring coloring);

  void apply(ViewerCommand command);
  bool quitRequested() const { return quit_; }
  // Whether SaveView was asked for since the last call.
  bool takeSaveRequest();

  DisplaySettings display;
  Rebuild rebuild;

 private:
  void setFrame(std::size_t index);
  std::size_t stepped(std::size_t frames, bool forward) const;

  std::vector<double> timestamps_;
  std::size_t current_ = 0;
  bool playing_ = false;
  int speed_index_ = kRealTimeSpeed;
  double play_time_ = 0;  // the recording's time that playback has reached [s]
  std::size_t chosen_ = 0;
  std::vector<bool> method_visible_;
  bool reference_visible_ = true;
  CameraMode camera_mode_ = CameraMode::BirdsEye;
  bool quit_ = false;
  bool save_requested_ = false;
};

}  // namespace lidarloc::viewer
