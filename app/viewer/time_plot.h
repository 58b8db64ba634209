#pragma once
// A small time plot drawn with ImGui's draw list: several series over shared times,
// a cursor at the current time; clicking or dragging in it moves the cursor.
#include <optional>
#include <string>
#include <vector>

namespace lidarloc::viewer {

struct PlotSeries {
  const std::vector<double>* values = nullptr;  // one per time (NaN: gap)
  float r = 0, g = 0, b = 0;
};

// Returns the time picked with the mouse, if any. width/height in pixels.
std::optional<double> timePlot(const char* id, const std::string& title, const std::vector<double>& times,
                               const std::vector<PlotSeries>& series, double cursor_time, float width, float height);

}  // namespace lidarloc::viewer
