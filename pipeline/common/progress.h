#pragma once
// A single progress line on stderr for long work: "label  done/total  rate/s  ETA".
#include <chrono>
#include <cstddef>
#include <string>

namespace lidarloc {

class Progress {
 public:
  // total == 0 means unknown. quiet suppresses all output (tests, --quiet).
  Progress(std::string label, std::size_t total, std::string unit = "frames", bool quiet = false);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void advance(std::size_t n = 1);
  // Ends the line with a summary; called by the destructor if not called before.
  void finish();
  double elapsedSeconds() const;

  // Global switch (set by --quiet) so library code need not thread a flag through.
  static void setQuiet(bool quiet);
  static bool quiet();

 private:
  void print(bool final);

  std::string label_;
  std::string unit_;
  std::size_t total_;
  std::size_t done_ = 0;
  bool quiet_;
  bool finished_ = false;
  bool interactive_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_;
};

}  // namespace lidarloc
