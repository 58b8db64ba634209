#pragma once
// Reading and writing JSON files, for every module: errors name the file; text that
// is not valid UTF-8 (paths on some file systems) never stops a finished result from
// being written.
#include <cstddef>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace lidarloc {

// Deeper nesting than this in a file we read is an error, not a stack overflow in
// the code that walks it.
inline constexpr std::size_t kMaxJsonDepth = 64;

// The document, or InputError naming the file: unreadable, not JSON, a number out
// of range, or nested deeper than kMaxJsonDepth.
nlohmann::json readJsonFile(const std::filesystem::path& file);
// The same for JSON text read from `file` (for the error messages).
nlohmann::json parseJsonText(const std::string& text, const std::filesystem::path& file);

// Indented text with a final newline; invalid UTF-8 is replaced by U+FFFD.
std::string dumpJson(const nlohmann::json& value);
// A value as it appears in an error message: compact, invalid UTF-8 replaced, at
// most about 80 characters.
std::string jsonForMessage(const nlohmann::json& value);

}  // namespace lidarloc
