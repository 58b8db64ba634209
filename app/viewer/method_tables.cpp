#include "app/viewer/method_tables.h"

#include <imgui.h>

#include <algorithm>

namespace lidarloc::viewer {
namespace {

const ImVec4 kBestValueColor(0.35f, 0.85f, 0.4f, 1.f);

// A table of a row-head column and one column per method, as tall as its rows, that
// scrolls sideways when the methods do not fit the panel's width.
bool beginMethodTable(const char* id, std::size_t methods, std::size_t rows) {
  const ImGuiStyle& style = ImGui::GetStyle();
  const float row_height = ImGui::GetTextLineHeight() + 2 * style.CellPadding.y;
  const float height = static_cast<float>(rows + 1) * row_height + style.ScrollbarSize + 2 * style.CellPadding.y;
  if (!ImGui::BeginTable(id, 1 + static_cast<int>(methods),
                         ImGuiTableFlags_Borders | ImGuiTableFlags_SizingFixedFit | ImGuiTableFlags_ScrollX,
                         ImVec2(0, height)))
    return false;
  ImGui::TableSetupScrollFreeze(1, 1);
  ImGui::TableSetupColumn("");
  return true;
}

}  // namespace

void frameReportTable(const std::vector<MethodResults>& methods, std::size_t frame) {
  if (!beginMethodTable("report", methods.size(), 6)) return;
  for (const MethodResults& m : methods) ImGui::TableSetupColumn(m.name.c_str());
  ImGui::TableHeadersRow();
  auto row = [&](const char* label, auto&& cell) {
    ImGui::TableNextRow();
    ImGui::TableNextColumn();
    ImGui::TextUnformatted(label);
    for (const MethodResults& m : methods) {
      ImGui::TableNextColumn();
      if (frame >= m.reports.size())
        ImGui::TextDisabled("-");
      else
        cell(m.reports[frame]);
    }
  };
  row("fitness [m^2]", [](const FrameReport& r) { ImGui::Text("%.4g", r.fitness); });
  row("inliers", [](const FrameReport& r) { ImGui::Text("%.1f %%", 100 * r.inlier_ratio); });
  row("iterations", [](const FrameReport& r) { ImGui::Text("%d%s", r.iterations, r.converged ? "" : " (not conv.)"); });
  row("points", [](const FrameReport& r) { ImGui::Text("%zu/%zu", r.points_used, r.points_in); });
  row("time", [](const FrameReport& r) { ImGui::Text("%.1f ms", r.time_ms); });
  row("flagged", [](const FrameReport& r) {
    if (r.flagged)
      ImGui::TextColored(ImVec4(1, 0.35f, 0.35f, 1), "yes %s", r.reason.c_str());
    else
      ImGui::TextUnformatted("no");
  });
  ImGui::EndTable();
}

void metricsTableView(const MetricsTable& table) {
  ImGui::PushTextWrapPos(0);
  ImGui::TextDisabled("%s", table.source.c_str());
  ImGui::PopTextWrapPos();
  if (!beginMethodTable("metrics", table.methods.size(), table.rows.size())) return;
  for (const std::string& m : table.methods) ImGui::TableSetupColumn(m.c_str());
  ImGui::TableHeadersRow();
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    ImGui::TableNextRow();
    ImGui::TableNextColumn();
    ImGui::TextUnformatted(table.rows[r].c_str());
    const std::vector<std::size_t>& best = table.best[r];
    for (std::size_t c = 0; c < table.cells[r].size(); ++c) {
      ImGui::TableNextColumn();
      if (std::find(best.begin(), best.end(), c) != best.end())
        ImGui::TextColored(kBestValueColor, "%s", table.cells[r][c].c_str());
      else
        ImGui::TextUnformatted(table.cells[r][c].c_str());
    }
  }
  ImGui::EndTable();
}

}  // namespace lidarloc::viewer
