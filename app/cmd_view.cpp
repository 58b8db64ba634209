// lidarloc view RESULTS [--gt RECORDING]: opens the interactive viewer. The viewer is
// its own executable (lidarloc-view, installed beside this one) because this process
// may bind OpenGL to OSMesa for headless rendering, which breaks on-screen windows.
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "app/commands.h"
#include "pipeline/common/error.h"

namespace lidarloc::app {
namespace fs = std::filesystem;
namespace {

fs::path viewerExecutable() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw Error("cannot locate the lidarloc executable (/proc/self/exe): " + ec.message());
  return self.parent_path() / "lidarloc-view";
}

}  // namespace

void registerViewCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "view",
      "Explore a run (and its recording) in an interactive window: lidarloc view RESULTS [--gt RECORDING] "
      "[--frame N] [--method M] ...; `lidarloc view --help` lists the viewer's options");
  // Every argument, --help included, goes to the viewer unchanged: it parses them.
  cmd->prefix_command();
  cmd->set_help_flag();
  cmd->callback([cmd] {
    const fs::path viewer = viewerExecutable();
    if (!fs::exists(viewer))
      throw Error("the viewer executable " + viewer.string() + " is missing (build the target lidarloc-view)");
    std::vector<std::string> args = {viewer.string()};
    for (const std::string& arg : cmd->remaining()) args.push_back(arg);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(viewer.c_str(), argv.data());
    throw Error("cannot start " + viewer.string() + ": " + std::strerror(errno));
  });
}

}  // namespace lidarloc::app
