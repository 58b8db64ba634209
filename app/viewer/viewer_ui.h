#pragma once
// The viewer's state and panels: one call of frame() per displayed frame builds the
// ImGui windows and renders the VTK views inside them.
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "app/viewer/run_data.h"
#include "app/viewer/scan_store.h"
#include "pipeline/common/atomic_output.h"

namespace lidarloc::viewer {

struct ViewerOptions {
  std::filesystem::path results;
  std::filesystem::path recording;
  std::filesystem::path metrics;     // metrics.json of `lidarloc eval`, or empty
  std::filesystem::path prior_map;   // a map folder of `lidarloc map` to show, or empty
  std::optional<std::size_t> frame;  // start at this frame index
  std::string method;                // method placing the scan; empty: the first
  std::string coloring = "height";   // height, intensity or scan
  bool scan_like_map = false;        // the current scan coloured as the map (else in its method's colour)
  bool swap_views = false;           // the pair view large, the 3D view small
  std::string camera = "birdseye";   // free, birdseye or follow
  float point_size = 2.f;
  MapOptions map;
  std::filesystem::path screenshot;  // whole window PNG, then go on (or exit)
  std::filesystem::path view_png;    // the 3D view alone PNG
  std::filesystem::path pair_png;    // the pair alignment view alone PNG
  bool force = false;                // the PNGs may replace files lidarloc did not write (never inputs)
  bool exit_after = false;
  bool play = false;   // start playing (scripted: capture at the end)
  bool stats = false;  // print frame and map timings on exit
  int width = 1600, height = 1000;
};

// What the viewer's PNGs may replace: the rules of every --out (atomic_output.h), its
// inputs being the folders it shows and every file it read.
OutputPolicy viewerOutputPolicy(const ViewerOptions& options);
// Writes a PNG the viewer made, checked against viewerOutputPolicy.
void writeViewerPng(const std::filesystem::path& path, const std::string& png, const ViewerOptions& options);

// A key press as the window reports it (GLFW key codes), repeats included.
struct KeyPress {
  int key = 0;
  bool shift = false, ctrl = false;
};

class ViewerUi {
 public:
  ViewerUi(ViewerData data, const ViewerOptions& options, std::function<void()> make_current,
           std::function<bool()> is_current);
  ~ViewerUi();

  void frame(int window_width, int window_height);
  // Queued by the window's key callback: ImGui 1.86 would miss a press and release
  // that fall within one frame.
  void keyPressed(const KeyPress& key);
  bool quitRequested() const;
  // The map is complete (or failed) and playback stopped: what a scripted screenshot
  // waits for.
  bool settled() const;
  std::size_t currentFrame() const;
  // Something moves on its own (playback, the map growing): draw again soon rather
  // than wait for input.
  bool animating() const;
  // The map's progress and build time, for --stats.
  std::string mapSummary() const;
  // Writes the main 3D view as last rendered.
  void saveView(const std::filesystem::path& path);
  // Writes the pair alignment view as last rendered.
  void savePair(const std::filesystem::path& path);

  // Defined in viewer_state.h, internal to the viewer.
  struct State;

 private:
  std::unique_ptr<State> s_;
};

}  // namespace lidarloc::viewer
