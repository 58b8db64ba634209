#pragma once
// ROS2 bags as recordings: a bag folder (metadata.yaml beside its .db3 files) or one
// .db3 file, read with SQLite, messages decoded from CDR; topics, timestamps and ground
// truth as in ROS1 bags (ros1_bag.h). Scans are read one at a time. MCAP storage is
// recognised and refused (not read yet).
#include <filesystem>

#include "pipeline/recording/recording.h"

namespace lidarloc {

// A folder with metadata.yaml, or a .db3 or .mcap file.
bool isRos2Bag(const std::filesystem::path& path);
Recording openRos2Bag(const std::filesystem::path& bag, const RecordingOptions& options);

}  // namespace lidarloc
