// The PCL methods' factories of the lean `lidarloc` CLI, which does not link PCL: each
// asks main() to run the command in lidarloc-full (see NotInThisExecutable).
#include "pipeline/common/error.h"
#include "pipeline/registration/pcl_methods.h"

namespace lidarloc {
namespace {

[[noreturn]] void inFullCli(const char* method) {
  throw NotInThisExecutable(std::string("registration method ") + method + " (PCL)");
}

}  // namespace

std::unique_ptr<Registration> createThesisIcp(const nlohmann::json&) { inFullCli("thesis-icp"); }
std::unique_ptr<Registration> createThesisVoxelIcp(const nlohmann::json&) { inFullCli("thesis-voxel-icp"); }
std::unique_ptr<Registration> createPclIcp(const nlohmann::json&) { inFullCli("pcl-icp"); }
std::unique_ptr<Registration> createPclIcpPlane(const nlohmann::json&) { inFullCli("pcl-icp-plane"); }
std::unique_ptr<Registration> createPclGicp(const nlohmann::json&) { inFullCli("pcl-gicp"); }
std::unique_ptr<Registration> createPclNdt(const nlohmann::json&) { inFullCli("pcl-ndt"); }

}  // namespace lidarloc
