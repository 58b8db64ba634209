#include "pipeline/common/progress.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>

namespace lidarloc {
namespace {
std::atomic<bool> g_quiet{false};

std::string formatDuration(double seconds) {
  if (seconds < 0 || seconds > 1e7) return "--";
  const long s = static_cast<long>(seconds + 0.5);
  char buf[32];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%ldh%02ldm", s / 3600, (s / 60) % 60);
  else if (s >= 60)
    std::snprintf(buf, sizeof buf, "%ldm%02lds", s / 60, s % 60);
  else
    std::snprintf(buf, sizeof buf, "%lds", s);
  return buf;
}
}  // namespace

void Progress::setQuiet(bool quiet) { g_quiet = quiet; }
bool Progress::quiet() { return g_quiet; }

Progress::Progress(std::string label, std::size_t total, std::string unit, bool quiet)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      quiet_(quiet || g_quiet),
      interactive_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

Progress::~Progress() { finish(); }

double Progress::elapsedSeconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::advance(std::size_t n) {
  done_ += n;
  const auto now = std::chrono::steady_clock::now();
  // A terminal gets a live line; a log gets a line every few seconds.
  const double interval = interactive_ ? 0.2 : 5.0;
  if (std::chrono::duration<double>(now - last_print_).count() >= interval) {
    last_print_ = now;
    print(false);
  }
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  print(true);
}

void Progress::print(bool final) {
  if (quiet_) return;
  const double elapsed = elapsedSeconds();
  const double rate = elapsed > 0 ? done_ / elapsed : 0.0;
  char line[256];
  if (final) {
    std::snprintf(line, sizeof line, "%s: %zu %s in %s (%.1f %s/s)", label_.c_str(), done_, unit_.c_str(),
                  formatDuration(elapsed).c_str(), rate, unit_.c_str());
  } else if (total_ > 0) {
    const double eta = rate > 0 ? (total_ - done_) / rate : -1;
    std::snprintf(line, sizeof line, "%s: %zu/%zu %s (%.0f%%), %.1f %s/s, ETA %s", label_.c_str(), done_, total_,
                  unit_.c_str(), 100.0 * done_ / total_, rate, unit_.c_str(), formatDuration(eta).c_str());
  } else {
    std::snprintf(line, sizeof line, "%s: %zu %s, %.1f %s/s", label_.c_str(), done_, unit_.c_str(), rate,
                  unit_.c_str());
  }
  if (interactive_)
    std::fprintf(stderr, "\r\033[K%s%s", line, final ? "\n" : "");
  else
    std::fprintf(stderr, "%s\n", line);
  std::fflush(stderr);
}

}  // namespace lidarloc
