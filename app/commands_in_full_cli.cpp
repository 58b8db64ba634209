// The lean `lidarloc`'s names for the commands of lidarloc-full (see commands.h).
#include "app/commands.h"
#include "pipeline/common/error.h"

namespace lidarloc::app {

void registerCommandOfFullCli(CLI::App& app, const char* name, const char* description) {
  auto* cmd = app.add_subcommand(name, description);
  // Every argument, --help included, is left for lidarloc-full to parse.
  cmd->prefix_command();
  cmd->set_help_flag();
  cmd->callback([name] { throw NotInThisExecutable(std::string("lidarloc ") + name); });
}

}  // namespace lidarloc::app
