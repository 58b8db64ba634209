#include "pipeline/recording/ros1_bag.h"

#include <bzlib.h>
#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <roslz4/lz4s.h>
#include <tf2_msgs/TFMessage.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <set>

#include "pipeline/common/error.h"
#include "pipeline/common/inputs.h"
#include "pipeline/recording/bag_recording.h"

namespace lidarloc {
namespace fs = std::filesystem;
namespace {

using bag::Bytes;
using bag::MessageKey;

// lz4, the better ratio of ROS1's two compressions, expands at most 255 times: no
// message of a sane bag is larger than that many times the bag.
constexpr std::uintmax_t kMaxExpansion = 255;
// Serialized geometry_msgs/TransformStamped with empty frame names.
constexpr std::uint32_t kMinTransformBytes = 4 + 8 + 4 + 4 + 3 * 8 + 4 * 8;

template <typename Message>
Message deserialize(const Bytes& bytes) {
  Message message;
  try {
    ros::serialization::IStream in(const_cast<std::uint8_t*>(bytes.data()), static_cast<std::uint32_t>(bytes.size()));
    ros::serialization::deserialize(in, message);
  } catch (const ros::Exception&) {
    throw rosmsg::MalformedMessage("truncated: the message ends inside its data");
  }
  return message;
}

bag::PoseMessage poseMessage(const std_msgs::Header& header, const geometry_msgs::Pose& pose) {
  bag::PoseMessage m;
  m.stamp = header.stamp.toSec();
  m.frame_id = header.frame_id;
  m.position = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  m.orientation = Eigen::Quaterniond(pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z);
  return m;
}

// A record header's fields: uint32 length, then name=value, filling the header exactly
// (ros::Header::parse reads whatever a length claims).
std::map<std::string, std::string> headerFields(const fs::path& path, const std::string& header) {
  std::map<std::string, std::string> fields;
  std::size_t f = 0;
  while (f < header.size()) {
    std::uint32_t length = 0;
    if (header.size() - f < 4) throw InputError(path, "damaged ROS1 bag: a header ends inside a field's length");
    std::memcpy(&length, header.data() + f, 4);
    if (length > header.size() - f - 4) throw InputError(path, "damaged ROS1 bag: a header field overruns its header");
    const std::string field = header.substr(f + 4, length);
    const std::size_t equals = field.find('=');
    if (equals != std::string::npos) fields[field.substr(0, equals)] = field.substr(equals + 1);
    f += 4 + length;
  }
  return fields;
}

std::uint64_t uint64Field(const std::map<std::string, std::string>& fields, const std::string& name) {
  std::uint64_t value = 0;
  const auto it = fields.find(name);
  if (it != fields.end() && it->second.size() == 8) std::memcpy(&value, it->second.data(), 8);
  return value;
}

char recordKind(const std::map<std::string, std::string>& fields) {
  const auto op = fields.find("op");
  return op != fields.end() && op->second.size() == 1 ? op->second[0] : '\0';
}

// The records of an uncompressed chunk, each within it with a well-formed header (and a
// connection's data a header too); where each starts.
std::set<std::uint32_t> chunkRecordStarts(const fs::path& path, const std::string& chunk) {
  std::set<std::uint32_t> starts;
  for (std::size_t at = 0; at < chunk.size();) {
    starts.insert(static_cast<std::uint32_t>(at));
    std::uint32_t header_size = 0, data_size = 0;
    if (chunk.size() - at < 4) throw InputError(path, "damaged ROS1 bag: a chunk ends inside a record's length");
    std::memcpy(&header_size, chunk.data() + at, 4);
    if (header_size > chunk.size() - at - 4 || chunk.size() - at - 4 - header_size < 4)
      throw InputError(path, "damaged ROS1 bag: a record in a chunk overruns the chunk");
    const auto fields = headerFields(path, chunk.substr(at + 4, header_size));
    std::memcpy(&data_size, chunk.data() + at + 4 + header_size, 4);
    const std::size_t data_at = at + 8 + header_size;
    if (data_size > chunk.size() - data_at)
      throw InputError(path, "damaged ROS1 bag: a record's data in a chunk overruns the chunk");
    if (recordKind(fields) == '\x07') headerFields(path, chunk.substr(data_at, data_size));
    at = data_at + data_size;
  }
  return starts;
}

// A compressed chunk's bytes, decompressed here to be checked as an uncompressed chunk's
// are: rosbag_storage parses the records inside either kind unchecked. `size` is the
// chunk's claim, already held to kMaxExpansion times the compressed bytes. Nothing for a
// compression that ROS1 does not have (rosbag_storage refuses those, naming it).
std::optional<std::string> decompressedChunk(const fs::path& path, const std::string& compression,
                                             std::string compressed, std::uint32_t size, std::uint64_t offset) {
  std::string chunk(size, '\0');
  unsigned int produced = size;
  const auto compressed_size = static_cast<unsigned int>(compressed.size());
  bool decompressed = false;
  if (compression == "bz2")
    decompressed =
        BZ2_bzBuffToBuffDecompress(chunk.data(), &produced, compressed.data(), compressed_size, 0, 0) == BZ_OK;
  else if (compression == "lz4")
    decompressed =
        roslz4_buffToBuffDecompress(compressed.data(), compressed_size, chunk.data(), &produced) == ROSLZ4_OK;
  else
    return std::nullopt;
  if (!decompressed || produced != size)
    throw InputError(path, "damaged ROS1 bag: the " + compression + " chunk at byte " + std::to_string(offset) +
                               " does not decompress to the " + std::to_string(size) + " bytes it claims");
  return chunk;
}

// The chunk offsets an index data record (version 1) lists.
std::vector<std::uint32_t> indexOffsets(const fs::path& path, const std::map<std::string, std::string>& fields,
                                        const std::string& data) {
  const auto count_field = fields.find("count");
  std::uint32_t count = 0;
  if (count_field != fields.end() && count_field->second.size() == 4)
    std::memcpy(&count, count_field->second.data(), 4);
  if (count > data.size() / 12) throw InputError(path, "damaged ROS1 bag: an index lists more entries than it holds");
  std::vector<std::uint32_t> offsets(count);
  for (std::uint32_t k = 0; k < count; ++k) std::memcpy(&offsets[k], data.data() + 12 * k + 8, 4);
  return offsets;
}

// rosbag_storage allocates what a record's lengths claim before it reads them, and
// parses what the bag's header and chunk infos point to: the bag's top-level records
// (header, chunks, index data, connections, chunk infos) are checked against the file's
// size first, each chunk's uncompressed size against its compressed size, connection
// data as a header, every position the records name must be where a record starts, and
// so must every index entry in the chunk it indexes (compressed chunks decompressed to
// see: a compressed bag is decompressed twice, here and when read).
void checkRecords(const fs::path& path, std::uintmax_t size) {
  std::ifstream in(path, std::ios::binary);
  const auto readInt = [&](std::uint64_t at) {
    std::uint32_t value = 0;
    in.seekg(static_cast<std::streamoff>(at));
    in.read(reinterpret_cast<char*>(&value), 4);
    if (in.gcount() != 4) throw InputError(path, "truncated ROS1 bag: a record's length lies past the end");
    return value;
  };
  const auto readBytes = [&](std::uint64_t at, std::uint32_t length) {
    std::string bytes(length, '\0');
    in.seekg(static_cast<std::streamoff>(at));
    in.read(bytes.data(), length);
    if (in.gcount() != static_cast<std::streamsize>(length)) throw InputError(path, "truncated ROS1 bag");
    return bytes;
  };
  constexpr std::uint64_t kMagicSize = 13;  // "#ROSBAG V2.0\n"
  std::set<std::uint64_t> record_starts;
  std::vector<std::uint64_t> named_positions;  // the index's and the chunks' positions
  // Where the records inside the last chunk start; rosbag_storage reads them where the
  // index data after it points, unchecked.
  std::optional<std::set<std::uint32_t>> chunk_record_starts;
  for (std::uint64_t offset = kMagicSize; offset < size;) {
    record_starts.insert(offset);
    const std::uint32_t header_size = readInt(offset);
    if (header_size > size - offset - 4)
      throw InputError(path, "damaged ROS1 bag: a record's header at byte " + std::to_string(offset) + " claims " +
                                 std::to_string(header_size) + " bytes, more than the file holds");
    const std::map<std::string, std::string> fields = headerFields(path, readBytes(offset + 4, header_size));
    const std::uint64_t data_at = offset + 4 + header_size;
    const std::uint32_t data_size = readInt(data_at);
    if (data_size > size - data_at - 4)
      throw InputError(path, "damaged ROS1 bag: a record at byte " + std::to_string(offset) + " claims " +
                                 std::to_string(data_size) + " bytes of data, more than the file holds");
    const char kind = recordKind(fields);
    if (kind == '\x03') named_positions.push_back(uint64Field(fields, "index_pos"));  // the bag header
    if (kind == '\x06') named_positions.push_back(uint64Field(fields, "chunk_pos"));  // a chunk info
    if (kind == '\x07') headerFields(path, readBytes(data_at + 4, data_size));        // a connection
    if (kind == '\x05') {                                                             // a chunk
      const auto compression = fields.find("compression");
      const bool compressed = compression == fields.end() || compression->second != "none";
      const auto chunk_size = fields.find("size");
      chunk_record_starts.reset();
      if (chunk_size != fields.end() && chunk_size->second.size() == 4) {
        std::uint32_t uncompressed = 0;
        std::memcpy(&uncompressed, chunk_size->second.data(), 4);
        if (compressed ? uncompressed > kMaxExpansion * std::max<std::uint64_t>(data_size, 1) ||
                             uncompressed > kMaxDecompressedBytes
                       : uncompressed != data_size)
          throw InputError(path, "damaged ROS1 bag: a chunk at byte " + std::to_string(offset) + " claims " +
                                     std::to_string(uncompressed) + " bytes from " + std::to_string(data_size));
        if (!compressed) {
          chunk_record_starts = chunkRecordStarts(path, readBytes(data_at + 4, data_size));
        } else if (compression != fields.end()) {
          const std::optional<std::string> chunk =
              decompressedChunk(path, compression->second, readBytes(data_at + 4, data_size), uncompressed, offset);
          if (chunk) chunk_record_starts = chunkRecordStarts(path, *chunk);
        }
      }
    }
    if (kind == '\x04' && chunk_record_starts)  // index data of the chunk before
      for (const std::uint32_t entry : indexOffsets(path, fields, readBytes(data_at + 4, data_size)))
        if (!chunk_record_starts->count(entry))
          throw InputError(path, "damaged ROS1 bag: an index entry points to byte " + std::to_string(entry) +
                                     " of a chunk, where no record starts");
    offset = data_at + 4 + data_size;
  }
  for (const std::uint64_t position : named_positions)
    if (position != 0 && !record_starts.count(position))
      throw InputError(
          path, "damaged ROS1 bag: a record points to byte " + std::to_string(position) + ", where no record starts");
}

// A ROS1 bag through rosbag_storage, which is not thread-safe: every read takes the lock.
class Ros1Bag final : public bag::MessageBag {
 public:
  explicit Ros1Bag(const fs::path& path) : path_(path), size_(fs::file_size(path)) {
    checkRecords(path, size_);
    try {
      bag_.open(path.string(), rosbag::bagmode::Read);
    } catch (const ros::Exception& e) {
      throw InputError(path, std::string("not a readable ROS1 bag: ") + e.what());
    }
  }

  const fs::path& path() const override { return path_; }
  std::string formatName() const override { return "ROS1 bag"; }

  std::map<std::string, std::string> topics() const override {
    std::lock_guard<std::mutex> lock(mutex_);
    std::map<std::string, std::string> topics;
    rosbag::View view(bag_);
    for (const rosbag::ConnectionInfo* c : view.getConnections()) topics[c->topic] = c->datatype;
    return topics;
  }

  void forEach(const std::string& topic, const Visitor& visit) const override {
    MessageKey last{-1, 0};  // record time [ns], place among the messages at that time
    visitRange(topic, ros::TIME_MIN, ros::TIME_MAX, [&](const rosbag::MessageInstance& m, const Bytes& bytes) {
      const auto time = static_cast<std::int64_t>(m.getTime().toNSec());
      const MessageKey key{time, time == last.primary ? last.secondary + 1 : 0};
      last = key;
      return visit(key, bytes);
    });
  }

  Bytes read(const std::string& topic, const MessageKey& key) const override {
    ros::Time time;
    time.fromNSec(static_cast<std::uint64_t>(key.primary));
    std::optional<Bytes> found;
    std::int64_t seen = 0;
    visitRange(topic, time, time, [&](const rosbag::MessageInstance&, const Bytes& bytes) {
      if (seen++ < key.secondary) return true;
      found = bytes;
      return false;
    });
    if (!found) throw InputError(path_, topic + ": a message is no longer in the bag's index");
    return std::move(*found);
  }

  rosmsg::PointCloud2View cloud(const Bytes& m) const override {
    return rosmsg::parseRos1PointCloud2(m.data(), m.size());
  }
  bag::PoseMessage odometry(const Bytes& m) const override {
    const auto odometry = deserialize<nav_msgs::Odometry>(m);
    bag::PoseMessage pose = poseMessage(odometry.header, odometry.pose.pose);
    pose.child_frame_id = odometry.child_frame_id;
    return pose;
  }
  bag::PoseMessage poseStamped(const Bytes& m) const override {
    const auto pose = deserialize<geometry_msgs::PoseStamped>(m);
    return poseMessage(pose.header, pose.pose);
  }
  std::vector<bag::TransformMessage> transforms(const Bytes& m) const override {
    // ROS's deserializer sizes the vector before it checks the data: check first.
    std::uint32_t count = 0;
    if (m.size() >= 4) std::memcpy(&count, m.data(), 4);
    if (count > m.size() / kMinTransformBytes)
      throw rosmsg::MalformedMessage("claims " + std::to_string(count) + " transforms, more than it holds");
    std::vector<bag::TransformMessage> transforms;
    for (const geometry_msgs::TransformStamped& t : deserialize<tf2_msgs::TFMessage>(m).transforms) {
      const auto& tr = t.transform.translation;
      const auto& r = t.transform.rotation;
      transforms.push_back({t.header.stamp.toSec(), t.header.frame_id, t.child_frame_id,
                            Eigen::Vector3d(tr.x, tr.y, tr.z), Eigen::Quaterniond(r.w, r.x, r.y, r.z)});
    }
    return transforms;
  }

 private:
  // Messages of topic recorded in [from, to], with their bytes.
  void visitRange(const std::string& topic, ros::Time from, ros::Time to,
                  const std::function<bool(const rosbag::MessageInstance&, const Bytes&)>& visit) const {
    std::lock_guard<std::mutex> lock(mutex_);
    try {
      rosbag::View view(bag_, rosbag::TopicQuery(topic), from, to);
      Bytes bytes;
      for (const rosbag::MessageInstance& m : view) {
        if (m.size() > kMaxExpansion * size_)
          throw InputError(path_, topic + ": a message claims " + std::to_string(m.size()) +
                                      " bytes, far more than the bag can hold");
        bytes.resize(m.size());
        ros::serialization::OStream out(bytes.data(), static_cast<std::uint32_t>(bytes.size()));
        m.write(out);
        if (!visit(m, bytes)) break;
      }
    } catch (const ros::Exception& e) {
      throw InputError(path_, topic + ": " + e.what() + " (truncated or damaged bag?)");
    }
  }

  fs::path path_;
  std::uintmax_t size_;
  mutable std::mutex mutex_;
  mutable rosbag::Bag bag_;
};

}  // namespace

bool isRos1Bag(const fs::path& path) {
  if (!fs::is_regular_file(path)) return false;
  std::ifstream in(path, std::ios::binary);
  char magic[13] = {};
  in.read(magic, sizeof magic);
  return in.gcount() == sizeof magic && std::string(magic, sizeof magic) == "#ROSBAG V2.0\n";
}

Recording openRos1Bag(const fs::path& path, const RecordingOptions& options) {
  return bag::openBagRecording(std::make_shared<const Ros1Bag>(path), Layout::Ros1Bag, options);
}

}  // namespace lidarloc
