// Fuzzes the sensor_msgs/PointCloud2 decoders on serialized messages, the bytes a bag
// record (ROS1) or row (ROS2, CDR) holds. Any outcome but a cloud of every valid point or MalformedMessage is a
// bug: libFuzzer reports crashes, sanitizer findings and allocations beyond its limit.
#include "pipeline/recording/pointcloud2.h"

namespace {

using Parser = lidarloc::rosmsg::PointCloud2View (*)(const std::uint8_t*, std::size_t);

void decode(Parser parse, const std::uint8_t* data, std::size_t size) {
  try {
    const lidarloc::rosmsg::PointCloud2View view = parse(data, size);
    lidarloc::ScanReadStats stats;
    const lidarloc::PointCloud cloud = lidarloc::rosmsg::decodePoints(view, stats);
    if (cloud.size() + stats.dropped_nonfinite != view.points() || cloud.intensity.size() != cloud.size() ||
        (cloud.hasTime() && cloud.time.size() != cloud.size()))
      __builtin_trap();  // every point is either decoded or counted as dropped
  } catch (const lidarloc::rosmsg::MalformedMessage&) {
  }
}

}  // namespace

// Each input through both serializations: ROS1's and ROS2's CDR.
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  decode(lidarloc::rosmsg::parseRos1PointCloud2, data, size);
  decode(lidarloc::rosmsg::parseCdrPointCloud2, data, size);
  return 0;
}
