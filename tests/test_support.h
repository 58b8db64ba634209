#pragma once
// Helpers shared by the tests: the shared real data (skipped when absent), scratch
// folders, and running the CLI.
#include <gtest/gtest.h>

#include <cstdlib>
#include <exception>
#include <filesystem>
#include <functional>
#include <string>

namespace lidarloc::test {

// ../shared/data/<name>, or empty when it is not there (the caller skips).
inline std::filesystem::path sharedData(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(LIDARLOC_SHARED_DATA_DIR) / name;
  return std::filesystem::exists(p) ? p : std::filesystem::path();
}

#define LIDARLOC_REQUIRE_SHARED(var, name)                              \
  const std::filesystem::path var = ::lidarloc::test::sharedData(name); \
  if (var.empty()) GTEST_SKIP() << "shared data " << name << " not present";

// A fresh, empty scratch folder unique to the running test.
inline std::filesystem::path scratchDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path dir = std::filesystem::path(LIDARLOC_TEST_BINARY_DIR) / "scratch" /
                              (std::string(info->test_suite_name()) + "." + info->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// Runs the lidarloc CLI with arguments; returns its exit status. Output goes to
// <scratch>/cli.out and cli.err when given.
inline int runCli(const std::string& args, const std::filesystem::path& log_prefix = {}) {
  std::string cmd = std::string(LIDARLOC_CLI) + " " + args;
  if (!log_prefix.empty()) cmd += " >" + (log_prefix.string() + ".out") + " 2>" + (log_prefix.string() + ".err");
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

inline std::string readText(const std::filesystem::path& p) {
  std::FILE* f = std::fopen(p.c_str(), "rb");
  if (!f) return {};
  std::string s;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
  std::fclose(f);
  return s;
}

// The message of what fn throws; empty when it returns.
inline std::string errorOf(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace lidarloc::test
