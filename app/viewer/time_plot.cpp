#include "app/viewer/time_plot.h"

#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "app/viewer/plot_range.h"

namespace lidarloc::viewer {

std::optional<double> timePlot(const char* id, const std::string& title, const std::vector<double>& times,
                               const std::vector<PlotSeries>& series, double cursor_time, float width, float height,
                               bool log_when_spread) {
  ImGui::PushID(id);
  const ImVec2 origin = ImGui::GetCursorScreenPos();
  ImGui::InvisibleButton("plot", ImVec2(width, height));
  const bool active = ImGui::IsItemActive();
  ImDrawList* draw = ImGui::GetWindowDrawList();
  const ImGuiStyle& style = ImGui::GetStyle();
  const ImU32 text_color = ImGui::GetColorU32(ImGuiCol_Text);
  const ImU32 dim_color = ImGui::GetColorU32(ImGuiCol_TextDisabled);
  draw->AddRectFilled(origin, ImVec2(origin.x + width, origin.y + height), ImGui::GetColorU32(ImGuiCol_FrameBg),
                      style.FrameRounding);

  const float line_h = ImGui::GetTextLineHeight();
  const ImVec2 plot_min(origin.x + 4, origin.y + line_h + 4);
  const ImVec2 plot_max(origin.x + width - 4, origin.y + height - 4);
  draw->AddText(ImVec2(origin.x + 4, origin.y + 2), text_color, title.c_str());

  std::vector<const std::vector<double>*> values;
  for (const PlotSeries& s : series) values.push_back(s.values);
  const std::optional<PlotRange> range = plotRange(values, log_when_spread);
  std::optional<double> picked;
  if (times.size() < 2 || !range) {
    draw->AddText(plot_min, dim_color, "no data");
    ImGui::PopID();
    return picked;
  }
  if (range->log) {
    const float title_width = ImGui::CalcTextSize(title.c_str()).x;
    draw->AddText(ImVec2(origin.x + 10 + title_width, origin.y + 2), dim_color, "(log)");
  }
  const double t0 = times.front(), t1 = std::max(times.back(), times.front() + 1e-9);
  auto toX = [&](double t) {
    return static_cast<float>(plot_min.x + (t - t0) / (t1 - t0) * (plot_max.x - plot_min.x));
  };
  auto toY = [&](double v) { return static_cast<float>(plot_max.y - range->fraction(v) * (plot_max.y - plot_min.y)); };

  char label[64];
  std::snprintf(label, sizeof label, "%.3g", range->hi);
  draw->AddText(ImVec2(plot_max.x - ImGui::CalcTextSize(label).x, origin.y + 2), dim_color, label);
  std::snprintf(label, sizeof label, "%.3g", range->lo);
  draw->AddText(ImVec2(plot_max.x - ImGui::CalcTextSize(label).x, plot_max.y - line_h), dim_color, label);

  draw->PushClipRect(plot_min, plot_max, true);
  // At most about two vertices per horizontal pixel: long recordings stay cheap.
  const std::size_t stride = std::max<std::size_t>(1, times.size() / static_cast<std::size_t>(2 * width + 1));
  std::vector<ImVec2> line;
  for (const PlotSeries& s : series) {
    const ImU32 color = ImGui::ColorConvertFloat4ToU32(ImVec4(s.r, s.g, s.b, 1.f));
    line.clear();
    auto flush = [&] {
      if (line.size() > 1) draw->AddPolyline(line.data(), static_cast<int>(line.size()), color, 0, 1.5f);
      line.clear();
    };
    for (std::size_t i = 0; i < times.size(); i += stride) {
      const double v = (*s.values)[i];
      if (!std::isfinite(v)) {
        flush();
        continue;
      }
      line.emplace_back(toX(times[i]), toY(v));
    }
    flush();
  }
  const float cursor_x = toX(cursor_time);
  draw->AddLine(ImVec2(cursor_x, plot_min.y), ImVec2(cursor_x, plot_max.y), IM_COL32(255, 70, 70, 255), 1.5f);
  draw->PopClipRect();

  if (active) {
    const float x = std::clamp(ImGui::GetIO().MousePos.x, plot_min.x, plot_max.x);
    picked = t0 + (x - plot_min.x) / (plot_max.x - plot_min.x) * (t1 - t0);
  }
  ImGui::PopID();
  return picked;
}

}  // namespace lidarloc::viewer
