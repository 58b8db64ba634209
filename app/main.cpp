// lidarloc: LIDAR localization in a simulated or real urban environment. This lean
// executable starts fast: it links neither PCL's registration methods nor the rendering
// layer, and runs lidarloc-full (beside it) for the commands that need them.
#include "app/commands.h"

int main(int argc, char** argv) {
  using namespace lidarloc::app;
  const FigureCommands in_full_cli = {
      [](CLI::App& app) { registerCommandOfFullCli(app, "demo", kDemoDescription); },
      [](CLI::App& app) { registerCommandOfFullCli(app, "render", kRenderDescription); },
      [](CLI::App& app) { registerCommandOfFullCli(app, "report", kReportDescription); },
      [](CLI::App& app) { registerCommandOfFullCli(app, "map-eval", kMapEvalDescription); },
  };
  return runCommandLine(argc, argv, in_full_cli);
}
