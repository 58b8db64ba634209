#pragma once
// Parameters of the registration methods and of the runner.
//
// Defaults live, documented, in assets/config/registration.json, one section per
// method (plus "plausibility" for the runner's checks):
//   { "<section>": { "summary": "...",
//                    "parameters": { "<key>": { "value": V, "range": [MIN, MAX], "doc": "..." } } } }
// Every numeric parameter has a range that the hardware and the algorithm can honour
// (MAX "cores" for thread counts: this machine's hardware threads); an override
// outside it is an error naming the parameter and the range.
// Users override them with a config file (JSON or YAML) of the plain form
//   { "<section>": { "<key>": V } }
// and with --set <section>.<key>=<value>. Every override must name a documented key
// and keep its type, so that a typo fails loudly instead of being ignored.
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace lidarloc {

class ParameterDefaults {
 public:
  // assets/config/registration.json, read once.
  static const ParameterDefaults& builtin();
  // Reads and validates a defaults file; throws InputError naming it.
  static ParameterDefaults load(const std::filesystem::path& file);

  const std::filesystem::path& file() const { return file_; }
  bool has(const std::string& section) const { return sections_.contains(section); }
  std::vector<std::string> sections() const;
  std::string summary(const std::string& section) const;
  // {key: {"value", "doc"}} of a section.
  const nlohmann::json& documented(const std::string& section) const;
  // {key: value} of a section.
  nlohmann::json values(const std::string& section) const;
  // The section's values with overrides applied; an unknown key or a value of the
  // wrong type throws Error naming the section and the key.
  nlohmann::json merged(const std::string& section, const nlohmann::json& overrides) const;

 private:
  std::filesystem::path file_;
  nlohmann::json sections_ = nlohmann::json::object();
};

// What the user asked for, section by section, remembering where each came from
// (for error messages).
class ParameterOverrides {
 public:
  // A JSON (.json) or YAML (.yaml, .yml) file {section: {key: value}}.
  void addFile(const std::filesystem::path& file);
  // "section.key=value"; the value is read as JSON where it parses (numbers, true,
  // false, quoted strings, arrays), else taken as a plain string.
  void addAssignment(const std::string& assignment);

  // The overrides of one section ({} when there are none).
  nlohmann::json section(const std::string& name) const;
  std::vector<std::string> sections() const;
  // Where a section's overrides came from ("--set", a file name).
  std::string origin(const std::string& section) const;

 private:
  void add(const std::string& section, const std::string& key, nlohmann::json value, const std::string& origin);

  nlohmann::json values_ = nlohmann::json::object();
  std::map<std::string, std::vector<std::string>> origins_;
};

// Reads a JSON or YAML document into JSON (by extension); throws InputError.
nlohmann::json readJsonOrYaml(const std::filesystem::path& file);

// Typed access to a method's merged parameters with messages that name the method.
class ParameterReader {
 public:
  ParameterReader(std::string owner, const nlohmann::json& params);
  // It keeps a reference: a temporary would be gone before the first read.
  ParameterReader(std::string owner, nlohmann::json&& params) = delete;
  double number(const std::string& key) const;
  // A number that must be > 0 (or >= 0 when zero_allowed).
  double positive(const std::string& key, bool zero_allowed = false) const;
  // A whole number >= minimum.
  int integer(const std::string& key, int minimum = 0) const;
  // A share: a number in [0, 1].
  double ratio(const std::string& key) const;
  bool flag(const std::string& key) const;
  std::string text(const std::string& key) const;
  // One of the listed words.
  std::string choice(const std::string& key, const std::vector<std::string>& allowed) const;

 private:
  const nlohmann::json& at(const std::string& key) const;

  std::string owner_;
  const nlohmann::json& params_;
};

}  // namespace lidarloc
