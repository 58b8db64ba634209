#pragma once
// Where the viewer's panels go in a window of a given size. Kept apart (and free of
// ImGui) so that the tests can check a screenshot region by region.
#include <algorithm>
#include <cstdint>

namespace lidarloc::viewer {

struct Rect {
  int x = 0, y = 0, width = 0, height = 0;  // pixels from the window's top-left corner
};

struct Layout {
  Rect controls;  // left column: data, methods, display, camera, metrics, frame report, help
  Rect view;      // the 3D view
  Rect pair;      // right column: the pair's alignment before / after
  Rect timeline;  // bottom: timeline and time plots
};

inline Layout layoutFor(int width, int height) {
  const int side = std::clamp(width * 22 / 100, 280, 420);
  const int right = std::clamp(width * 22 / 100, 260, 440);
  const int bottom = std::clamp(height * 30 / 100, 230, 340);
  Layout l;
  l.controls = {0, 0, side, height};
  l.timeline = {side, height - bottom, width - side, bottom};
  l.view = {side, 0, width - side - right, height - bottom};
  l.pair = {width - right, 0, right, height - bottom};
  return l;
}

// Opaque panel background (ImGui's dark style, alpha 1), so screenshots show it exactly.
constexpr std::uint8_t kPanelBackground[3] = {15, 15, 15};
// Background of the 3D views (white, as in the figures).
constexpr float kViewBackground[3] = {1.f, 1.f, 1.f};

}  // namespace lidarloc::viewer
