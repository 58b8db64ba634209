// Fuzzes the sensor_msgs/PointCloud2 decoder on serialized messages, the bytes a bag
// record holds. Any outcome but a cloud of every valid point or MalformedMessage is a
// bug: libFuzzer reports crashes, sanitizer findings and allocations beyond its limit.
#include "pipeline/recording/pointcloud2.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const lidarloc::ros1::PointCloud2View view = lidarloc::ros1::parsePointCloud2(data, size);
    lidarloc::ScanReadStats stats;
    const lidarloc::PointCloud cloud = lidarloc::ros1::decodePoints(view, stats);
    if (cloud.size() + stats.dropped_nonfinite != view.points() || cloud.intensity.size() != cloud.size() ||
        (cloud.hasTime() && cloud.time.size() != cloud.size()))
      __builtin_trap();  // every point is either decoded or counted as dropped
  } catch (const lidarloc::ros1::MalformedMessage&) {
  }
  return 0;
}
