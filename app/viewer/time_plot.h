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
// log_when_spread: a log scale when the series lie decades apart (plot_range.h).
std::optional<double> timePlot(const char* id, const std::string& title, const std::vector<double>& times,
                               const std::vector<PlotSeries>& series, double cursor_time, float width, float height,
                               bool log_when_spread = false);

}  // namespace lidarloc::viewer
