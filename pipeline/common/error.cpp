#include "pipeline/common/error.h"

namespace lidarloc {

InputError::InputError(const std::filesystem::path& file, const std::string& message)
    : Error(file.string() + ": " + message), file_(file) {}

InputError::InputError(const std::filesystem::path& file, std::size_t line, const std::string& message)
    : Error(file.string() + ":" + std::to_string(line) + ": " + message), file_(file), line_(line) {}

}  // namespace lidarloc
