// lidarloc: LIDAR localization in a simulated or real urban environment.
#include <csignal>
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "app/commands.h"
#include "lidarloc/version.h"
#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/progress.h"

namespace {
void onInterrupt(int) {
  // Second Ctrl-C kills at once; the first lets the running loop clean up.
  if (lidarloc::interruptRequested()) std::_Exit(130);
  lidarloc::requestInterrupt();
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"lidarloc: LIDAR localization of a vehicle in a simulated or real urban environment"};
  app.set_version_flag("--version", std::string("lidarloc ") + lidarloc::kVersion);
  app.require_subcommand(1);
  bool quiet = false;
  app.add_flag("-q,--quiet", quiet, "No progress output on stderr");
  app.parse_complete_callback([&] { lidarloc::Progress::setQuiet(quiet); });

  lidarloc::app::registerDemoCommand(app);
  lidarloc::app::registerSimulateCommand(app);
  lidarloc::app::registerInfoCommand(app);
  lidarloc::app::registerRunCommand(app);
  lidarloc::app::registerEvalCommand(app);
  lidarloc::app::registerRenderCommand(app);
  lidarloc::app::registerReportCommand(app);
  lidarloc::app::registerBenchCommand(app);
  lidarloc::app::registerViewCommand(app);

  std::signal(SIGINT, onInterrupt);
  std::signal(SIGTERM, onInterrupt);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lidarloc: error: %s\n", e.what());
    return lidarloc::interruptRequested() ? 130 : 1;
  }
  return 0;
}
