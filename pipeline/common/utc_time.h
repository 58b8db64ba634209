#pragma once
// The current time in UTC as text, for what lidarloc writes (markers, reports).
#include <string>

namespace lidarloc {

// Now, formatted by strftime (e.g. "%Y-%m-%dT%H:%M:%SZ").
std::string utcTime(const char* strftime_format);

}  // namespace lidarloc
