// lidarloc-full: every lidarloc command with everything linked (PCL's methods, the
// rendering layer); the lean `lidarloc` runs it for demo, render, report and the PCL
// methods. The same command line works with either.
#include "app/commands.h"

int main(int argc, char** argv) {
  using namespace lidarloc::app;
  return runCommandLine(argc, argv,
                        {registerDemoCommand, registerRenderCommand, registerReportCommand, registerMapEvalCommand});
}
