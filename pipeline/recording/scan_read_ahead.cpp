#include "pipeline/recording/scan_read_ahead.h"

#include <algorithm>
#include <numeric>

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <tbb/info.h>
#include <tbb/task_arena.h>

#include "pipeline/common/error.h"

namespace lidarloc {

namespace {
std::vector<std::size_t> firstFrames(std::size_t count) {
  std::vector<std::size_t> frames(count);
  std::iota(frames.begin(), frames.end(), std::size_t{0});
  return frames;
}
}  // namespace

ScanReadAhead::ScanReadAhead(const Recording& recording, std::vector<std::size_t> frames, std::size_t depth)
    : recording_(recording),
      frames_(std::move(frames)),
      depth_(depth > 0 ? depth : 1),
      reader_([this] { readAll(); }) {}

ScanReadAhead::ScanReadAhead(const Recording& recording, std::size_t count, std::size_t depth)
    : ScanReadAhead(recording, firstFrames(count), depth) {}

ScanReadAhead::~ScanReadAhead() {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  reader_.join();
}

void ScanReadAhead::readAll() {
  // Below the registration's threads, so that on two cores reading fills the gaps the
  // registration leaves instead of preempting its parallel loops (measured: ASCII PLY
  // runs a few per cent faster than at equal priority). Best effort: failing to lower it costs
  // only speed.
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);
  // At most half the cores parse a scan in parallel (ASCII bodies): the registration keeps
  // the others busy. On two cores a scan is parsed in one piece, without the counting and
  // joining of chunks and without taking the registration's worker (measured there, ASCII
  // PLY read ahead: 81-88 -> 87-93 frames/s).
  tbb::task_arena reading(std::max(1, tbb::info::default_concurrency() / 2));
  for (const std::size_t frame_index : frames_) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [&] { return stop_ || ready_.size() < depth_; });
      if (stop_) return;
    }
    try {
      Frame frame = reading.execute([&] { return recording_.load(frame_index); });
      const std::lock_guard<std::mutex> lock(mutex_);
      ready_.push_back(std::move(frame));
    } catch (...) {
      const std::lock_guard<std::mutex> lock(mutex_);
      error_ = std::current_exception();
    }
    changed_.notify_all();
    if (error_) return;  // only this thread writes error_
  }
}

Frame ScanReadAhead::next() {
  if (handed_out_ >= frames_.size())
    throw Error("read ahead: frame " + std::to_string(handed_out_ + 1) + " asked of " + std::to_string(frames_.size()));
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return !ready_.empty() || error_; });
  if (ready_.empty()) std::rethrow_exception(error_);
  Frame frame = std::move(ready_.front());
  ready_.pop_front();
  ++handed_out_;
  lock.unlock();
  changed_.notify_all();
  return frame;
}

}  // namespace lidarloc
