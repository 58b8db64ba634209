#pragma once
// Scans read ahead of their use: one thread loads frames of a recording in order into
// a bounded queue, so that reading and parsing a scan overlap the work on the
// one before, and memory does not grow with the recording's length.
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "pipeline/recording/recording.h"

namespace lidarloc {

class ScanReadAhead {
 public:
  // Holds at most `depth` frames besides the one handed out last. The recording must
  // outlive this, and nothing else may load from it meanwhile (bag readers keep state).
  ScanReadAhead(const Recording& recording, std::vector<std::size_t> frames, std::size_t depth = 2);
  // Frames 0..count-1.
  ScanReadAhead(const Recording& recording, std::size_t count, std::size_t depth = 2);
  // Stops reading (a frame being read is finished first) and joins the thread.
  ~ScanReadAhead();
  ScanReadAhead(const ScanReadAhead&) = delete;
  ScanReadAhead& operator=(const ScanReadAhead&) = delete;

  // The next frame, in the order given. What loading it threw is rethrown here, after
  // every frame before it was handed out.
  Frame next();

 private:
  void readAll();

  const Recording& recording_;
  const std::vector<std::size_t> frames_;
  const std::size_t depth_;
  std::size_t handed_out_ = 0;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Frame> ready_;
  std::exception_ptr error_;
  bool stop_ = false;
  std::thread reader_;  // last: started once everything above exists
};

}  // namespace lidarloc
