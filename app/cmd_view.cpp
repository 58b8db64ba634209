// lidarloc view RESULTS [--gt RECORDING]: opens the interactive viewer. The viewer is
// its own executable (lidarloc-view, installed beside this one) because this process
// may bind OpenGL to OSMesa for headless rendering, which breaks on-screen windows.
#include <string>
#include <vector>

#include "app/commands.h"

namespace lidarloc::app {

void registerViewCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "view",
      "Explore a run (and its recording) in an interactive window: lidarloc view RESULTS [--gt RECORDING] "
      "[--frame N] [--method M] ...; `lidarloc view --help` lists the viewer's options");
  // Every argument, --help included, goes to the viewer unchanged: it parses them.
  cmd->prefix_command();
  cmd->set_help_flag();
  cmd->callback([cmd] {
    std::vector<std::string> args = {""};
    for (const std::string& arg : cmd->remaining()) args.push_back(arg);
    execSibling("lidarloc-view", args);
  });
}

}  // namespace lidarloc::app
