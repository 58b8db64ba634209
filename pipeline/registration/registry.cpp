// The method table behind createRegistration: one line per method.
#include "pipeline/registration/registry.h"

#include <algorithm>

#include "pipeline/common/error.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/registration/odometry/lidarloc_odometry.h"
#include "pipeline/registration/pcl_methods.h"

namespace lidarloc {
namespace {

using Factory = std::unique_ptr<Registration> (*)(const nlohmann::json& params);

struct MethodEntry {
  const char* name;
  Factory create;
};

// In the order `--method all` runs them and tables list them.
const std::vector<MethodEntry>& methodTable() {
  static const std::vector<MethodEntry> table = {
      {"lidarloc", createLidarlocOdometry},
      {"thesis-icp", createThesisIcp},
      {"thesis-voxel-icp", createThesisVoxelIcp},
      {"pcl-icp", createPclIcp},
      {"pcl-icp-plane", createPclIcpPlane},
      {"pcl-gicp", createPclGicp},
      {"pcl-ndt", createPclNdt},
  };
  return table;
}

}  // namespace

std::vector<std::string> registrationMethods() {
  std::vector<std::string> names;
  for (const MethodEntry& m : methodTable()) names.emplace_back(m.name);
  return names;
}

std::unique_ptr<Registration> createRegistration(const std::string& method, const nlohmann::json& params) {
  const auto& table = methodTable();
  const auto it = std::find_if(table.begin(), table.end(), [&](const MethodEntry& m) { return method == m.name; });
  if (it == table.end()) {
    std::string known;
    for (const MethodEntry& m : table) known += (known.empty() ? "" : ", ") + std::string(m.name);
    throw Error("unknown registration method '" + method + "' (methods: " + known + ")");
  }
  // A method documented in the defaults file gets its defaults merged and its
  // overrides checked; one without a section there gets the overrides as given.
  const ParameterDefaults& defaults = ParameterDefaults::builtin();
  return it->create(defaults.has(method) ? defaults.merged(method, params) : params);
}

}  // namespace lidarloc
