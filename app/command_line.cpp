// The command line both executables share (see commands.h): commands, signals, errors.
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>

#include <CLI/CLI.hpp>

#include "app/commands.h"
#include "lidarloc/version.h"
#include "pipeline/common/allocation.h"
#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/progress.h"

namespace {
std::atomic<int> g_signals{0};

// The first Ctrl-C asks the running loop to stop and clean up. A second one (GNU
// timeout sends the signal to the process and to its group) must not cut the
// clean-up short; only a third quits at once, and may leave staging folders.
void onInterrupt(int) {
  const int count = ++g_signals;
  lidarloc::requestInterrupt();
  if (count >= 3) {
    static const char kMessage[] = "lidarloc: interrupted three times: quitting without clean-up\n";
    [[maybe_unused]] const ssize_t written = ::write(STDERR_FILENO, kMessage, sizeof kMessage - 1);
    std::_Exit(130);
  }
}

void printInterrupted() {
  const auto& kept = lidarloc::committedOutputs();
  if (kept.empty()) {
    std::fprintf(stderr, "interrupted: nothing written\n");
    return;
  }
  std::fprintf(stderr, "interrupted: kept the outputs completed before the interrupt:");
  for (const auto& path : kept) std::fprintf(stderr, " %s", path.c_str());
  std::fprintf(stderr, "; nothing else written\n");
}
}  // namespace

namespace lidarloc::app {

int runCommandLine(int argc, char** argv, const FigureCommands& figures) {
  lidarloc::keepScanSizedAllocations();
  CLI::App app{"lidarloc: LIDAR localization of a vehicle in a simulated or real urban environment"};
  app.set_version_flag("--version", std::string("lidarloc ") + lidarloc::kVersion);
  app.require_subcommand(1);
  bool quiet = false;
  app.add_flag("-q,--quiet", quiet, "No progress output on stderr");
  app.parse_complete_callback([&] { lidarloc::Progress::setQuiet(quiet); });

  figures.demo(app);
  registerSimulateCommand(app);
  registerInfoCommand(app);
  registerRunCommand(app);
  registerMapCommand(app);
  figures.map_eval(app);
  registerLocalizeCommand(app);
  registerSlamCommand(app);
  registerEvalCommand(app);
  figures.render(app);
  figures.report(app);
  registerBenchCommand(app);
  registerSweepCommand(app);
  registerViewCommand(app);

  struct sigaction action {};
  action.sa_handler = onInterrupt;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const lidarloc::NotInThisExecutable& e) {
    if (!lidarloc::interruptRequested()) {
      try {
        execSibling("lidarloc-full", std::vector<std::string>(argv, argv + argc));
      } catch (const std::exception& start) {
        std::fprintf(stderr, "lidarloc: error: %s needs lidarloc-full: %s\n", e.what(), start.what());
        return 1;
      }
    }
    printInterrupted();
    return 130;
  } catch (const std::exception& e) {
    // Work stopped by the interrupt may end in another error; the interrupt is the cause.
    if (lidarloc::interruptRequested()) {
      printInterrupted();
      return 130;
    }
    std::fprintf(stderr, "lidarloc: error: %s\n", e.what());
    return 1;
  }
  if (lidarloc::interruptRequested()) {
    // Interrupted after its outputs were all in place: the command finished.
    std::fprintf(stderr, "interrupted after the outputs were complete\n");
    return 130;
  }
  return 0;
}

}  // namespace lidarloc::app
