#pragma once
// The registration methods by name: the table behind `lidarloc run --method`.
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipeline/registration/registration.h"

namespace lidarloc {

// Method names accepted by createRegistration, in a stable order.
std::vector<std::string> registrationMethods();
// params: method-specific overrides of the documented defaults (see assets/config).
std::unique_ptr<Registration> createRegistration(const std::string& method, const nlohmann::json& params = {});

}  // namespace lidarloc
