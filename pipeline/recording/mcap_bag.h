#pragma once
// ROS2 bags in MCAP storage (https://mcap.dev): one .mcap file read record by record,
// chunks uncompressed, lz4 (frame format) or zstd; CDR messages of ROS2 schemas. The
// file is scanned once for its channels and where each message lies; messages are read
// again from there (one decompressed chunk kept), so memory does not grow with the bag.
#include <filesystem>
#include <memory>

#include "pipeline/recording/bag_recording.h"

namespace lidarloc {

std::shared_ptr<const bag::MessageBag> openMcapBag(const std::filesystem::path& path,
                                                   const std::filesystem::path& shown_as);

}  // namespace lidarloc
