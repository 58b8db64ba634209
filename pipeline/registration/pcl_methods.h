#pragma once
// Factories of the PCL-based methods. Their PCL code lives in two translation units
// (pcl_icp.cpp: the ICP variants; pcl_gicp_ndt.cpp: GICP and NDT) so that PCL's heavy
// registration headers are compiled only there. params are complete (defaults merged).
#include <memory>
#include <nlohmann/json.hpp>

#include "pipeline/registration/registration.h"

namespace lidarloc {

std::unique_ptr<Registration> createThesisIcp(const nlohmann::json& params);
std::unique_ptr<Registration> createThesisVoxelIcp(const nlohmann::json& params);
std::unique_ptr<Registration> createPclIcp(const nlohmann::json& params);
std::unique_ptr<Registration> createPclIcpPlane(const nlohmann::json& params);
std::unique_ptr<Registration> createPclGicp(const nlohmann::json& params);
std::unique_ptr<Registration> createPclNdt(const nlohmann::json& params);

}  // namespace lidarloc
