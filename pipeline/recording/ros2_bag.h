#pragma once
// ROS2 bags as recordings: a bag folder (metadata.yaml beside its .db3 files or one
// .mcap file), one .db3 file (read with SQLite) or one .mcap file (mcap_bag.h);
// messages decoded from CDR; topics, timestamps and ground truth as in ROS1 bags
// (ros1_bag.h). Scans are read one at a time.
#include <filesystem>

#include "pipeline/recording/recording.h"

namespace lidarloc {

// A folder with metadata.yaml, or a .db3 or .mcap file.
bool isRos2Bag(const std::filesystem::path& path);
Recording openRos2Bag(const std::filesystem::path& bag, const RecordingOptions& options);

}  // namespace lidarloc
