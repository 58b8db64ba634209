// Running the executables installed beside this one (see commands.h).
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "app/commands.h"
#include "pipeline/common/error.h"

namespace lidarloc::app {
namespace fs = std::filesystem;

void execSibling(const std::string& name, const std::vector<std::string>& args) {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw Error("cannot locate the lidarloc executable (/proc/self/exe): " + ec.message());
  const fs::path sibling = self.parent_path() / name;
  if (sibling == self) throw Error("is not linked into " + self.string() + " itself");
  if (!fs::exists(sibling))
    throw Error("the executable " + sibling.string() + " is missing (build the target " + name + ")");
  std::vector<std::string> copy = args;
  if (copy.empty()) copy.emplace_back();
  if (copy.front().empty()) copy.front() = sibling.string();
  std::vector<char*> argv;
  for (std::string& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  execv(sibling.c_str(), argv.data());
  throw Error("cannot start " + sibling.string() + ": " + std::strerror(errno));
}

}  // namespace lidarloc::app
