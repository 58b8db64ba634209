#include "pipeline/common/atomic_output.h"

#include <unistd.h>

#include <atomic>
#include <fstream>
#include <system_error>

#include "pipeline/common/error.h"

namespace lidarloc {
namespace fs = std::filesystem;
namespace {
std::atomic<bool> g_interrupted{false};

fs::path stagingName(const fs::path& target) {
  fs::path name = target;
  if (!name.has_filename()) name = name.parent_path();
  return name.string() + ".partial-" + std::to_string(::getpid());
}
}  // namespace

bool interruptRequested() { return g_interrupted.load(std::memory_order_relaxed); }
void requestInterrupt() { g_interrupted = true; }
void throwIfInterrupted() {
  if (interruptRequested()) throw Error("interrupted: no output was completed");
}

AtomicDirectory::AtomicDirectory(fs::path target) : target_(std::move(target)) {
  if (!target_.has_filename()) target_ = target_.parent_path();
  staging_ = stagingName(target_);
  std::error_code ec;
  fs::remove_all(staging_, ec);
  if (!target_.parent_path().empty()) fs::create_directories(target_.parent_path(), ec);
  if (!fs::create_directories(staging_, ec) || ec)
    throw Error("cannot create output directory " + staging_.string() + ": " + ec.message());
}

AtomicDirectory::~AtomicDirectory() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

void AtomicDirectory::commit() {
  std::error_code ec;
  if (fs::exists(target_, ec)) fs::remove_all(target_, ec);
  fs::rename(staging_, target_, ec);
  if (ec) throw Error("cannot move " + staging_.string() + " to " + target_.string() + ": " + ec.message());
  committed_ = true;
}

void writeFileAtomically(const fs::path& path, const std::string& contents) {
  const fs::path tmp = stagingName(path);
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw Error("cannot write " + tmp.string());
    out << contents;
    if (!out) throw Error("write failed: " + tmp.string());
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw Error("cannot move " + tmp.string() + " to " + path.string());
  }
}

}  // namespace lidarloc
