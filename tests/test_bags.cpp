// ROS bags as recordings, each test on both versions: ROS1 bags written at test time by
// ROS's own writer (python3-rosbag, tests/bag_writers/ros1_bag_from_json.py), ROS2
// bags by Foxglove's CDR serializer and the sqlite3 tool (ros2_bag_from_json.js) from
// the same description. Every PointCloud2 layout the readers claim, ground truth
// interpolated and moved to the LIDAR, and bad bags.
#include <bzlib.h>
#include <gtest/gtest.h>
#include <roslz4/lz4s.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <random>
#include <map>
#include <nlohmann/json.hpp>

#include "pipeline/common/error.h"
#include "pipeline/recording/poses_io.h"
#include "pipeline/recording/recording.h"
#include "tests/test_support.h"

using namespace lidarloc;
using lidarloc::test::errorOf;
using lidarloc::test::readText;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// sensor_msgs/PointField datatypes.
constexpr int kUint16 = 4, kUint32 = 6, kFloat32 = 7, kFloat64 = 8, kUint8 = 2;

json field(const std::string& name, int offset, int datatype) { return json::array({name, offset, datatype, 1}); }

json xyzIntensityFields() {
  return json::array(
      {field("x", 0, kFloat32), field("y", 4, kFloat32), field("z", 8, kFloat32), field("intensity", 16, kFloat32)});
}

json cloud(const std::string& topic, double stamp, const std::string& frame, const json& fields, int point_step,
           const json& points) {
  return {{"type", "cloud"},  {"topic", topic},           {"stamp", stamp},  {"frame_id", frame},
          {"fields", fields}, {"point_step", point_step}, {"points", points}};
}

json twoPoints() { return json::array({json::array({1, 2, 3, 0}), json::array({4, 5, 6, 0})}); }

// count clouds of points on /points, 10 Hz from t = 1 s.
json scansOnPoints(int count, const json& points) {
  json messages = json::array();
  for (int i = 0; i < count; ++i)
    messages.push_back(cloud("/points", 1 + 0.1 * i, "lidar", xyzIntensityFields(), 20, points));
  return messages;
}

json quaternionYaw(double yaw_deg) {
  const double h = yaw_deg * M_PI / 360;
  return json::array({0.0, 0.0, std::sin(h), std::cos(h)});
}

json odometry(const std::string& topic, double stamp, const std::string& child, const json& position, double yaw_deg) {
  return {{"type", "odometry"},
          {"topic", topic},
          {"stamp", stamp},
          {"frame_id", "map"},
          {"child_frame_id", child},
          {"position", position},
          {"orientation", quaternionYaw(yaw_deg)}};
}

json transforms(const std::string& topic, double stamp, const std::string& parent, const std::string& child,
                const json& translation, double yaw_deg) {
  return {{"type", "tf"},
          {"topic", topic},
          {"stamp", stamp},
          {"transforms", json::array({json::array({parent, child, translation, quaternionYaw(yaw_deg)})})}};
}

enum class BagFormat { Ros1, Ros2Sqlite, Ros2Mcap };

// Writes dir/name.bag (ROS1, with the given chunk compression) or the bag folder
// dir/name (ROS2; MCAP chunks compressed likewise, bz2 as zstd); fails the test (not
// skips) when the writer fails.
fs::path writeBag(BagFormat format, const fs::path& dir, const std::string& name, const json& messages,
                  const std::string& compression = "none") {
  const bool ros1 = format == BagFormat::Ros1;
  const fs::path bag = dir / (ros1 ? name + ".bag" : name);
  const fs::path spec = dir / (name + ".json"), log = dir / (name + ".log");
  std::ofstream(spec) << json{{"compression", compression}, {"messages", messages}}.dump();
  const std::string writer =
      ros1 ? "/usr/bin/python3 '" LIDARLOC_ROS1_BAG_WRITER "'" : "node '" LIDARLOC_ROS2_BAG_WRITER "'";
  const std::string storage = format == BagFormat::Ros2Mcap ? " mcap" : "";
  const std::string command =
      writer + " '" + spec.string() + "' '" + bag.string() + "'" + storage + " >'" + log.string() + "' 2>&1";
  EXPECT_EQ(std::system(command.c_str()), 0) << "the bag writer failed (python3-rosbag, node and "
                                                "tests/bag_writers/node_modules installed by scripts/setup?):\n"
                                             << readText(log);
  return bag;
}

class Bags : public ::testing::TestWithParam<BagFormat> {};
class BagsCli : public ::testing::TestWithParam<BagFormat> {};

Pose yawPose(double x, double y, double z, double yaw_deg) {
  return makePose(Eigen::Vector3d(x, y, z), RollPitchYaw{0, 0, yaw_deg * M_PI / 180});
}

// genpy truncates stamps to whole nanoseconds: interpolation fractions differ by ~1e-8.
void expectPoseNear(const Pose& actual, const Pose& expected, double tolerance = 1e-6) {
  EXPECT_LT((actual.translation() - expected.translation()).norm(), tolerance)
      << actual.translation().transpose() << " vs " << expected.translation().transpose();
  EXPECT_LT(rotationAngle(actual.rotation().transpose() * expected.rotation()), tolerance);
}

void expectErrorMentions(const std::string& error, std::initializer_list<std::string> fragments) {
  ASSERT_FALSE(error.empty()) << "expected an error";
  for (const std::string& f : fragments) EXPECT_NE(error.find(f), std::string::npos) << error << "\nlacks: " << f;
}

}  // namespace

TEST_P(Bags, ReadCloudsOfEveryFieldLayout) {
  const fs::path dir = test::scratchDir();
  // /padded: float32 x y z, 4 bytes of padding, intensity, padding to 32 bytes; a NaN point.
  // /wide: float64 x y z big-endian, uint16 reflectivity, Ouster's uint32 't' in ns.
  // /organized: 2 x 2 points, rows padded by 8 bytes, absolute float64 'timestamp'.
  const json wide_fields = json::array({field("x", 0, kFloat64), field("y", 8, kFloat64), field("z", 16, kFloat64),
                                        field("reflectivity", 24, kUint16), field("t", 28, kUint32)});
  const json organized_fields = json::array(
      {field("x", 0, kFloat32), field("y", 4, kFloat32), field("z", 8, kFloat32), field("timestamp", 16, kFloat64)});
  constexpr double kStamp = 1.7e9;  // absolute times are seconds since 1970
  json organized =
      cloud("/organized", kStamp, "lidar", organized_fields, 24,
            json::array({json::array({1, 2, 3, kStamp + 0.01}), json::array({4, 5, 6, kStamp + 0.02}),
                         json::array({7, 8, 9, kStamp + 0.03}), json::array({10, 11, 12, kStamp + 0.04})}));
  organized["height"] = 2;
  organized["row_step"] = 2 * 24 + 8;
  json wide =
      cloud("/wide", 100.0, "lidar", wide_fields, 32, json::array({json::array({1.5, -2.25, 3.125, 100, 50000000})}));
  wide["is_bigendian"] = true;
  const fs::path bag =
      writeBag(GetParam(), dir, "layouts",
               json::array({cloud("/padded", 100.0, "lidar", xyzIntensityFields(), 32,
                                  json::array({json::array({1, 2, 3, 0.5}), json::array({nullptr, 0, 0, 0}),
                                               json::array({4, 5, 6, 0.25})})),
                            wide, organized}),
               "lz4");

  const std::string several = errorOf([&] { Recording::open(bag); });
  expectErrorMentions(several, {bag.string(), "several PointCloud2 topics", "/padded", "/wide", "--lidar-topic"});

  const Recording padded = Recording::open(bag, {"/padded", ""});
  EXPECT_EQ(padded.layout(), GetParam() == BagFormat::Ros1 ? Layout::Ros1Bag : Layout::Ros2Bag);
  EXPECT_NE(padded.conventions().front().find(GetParam() == BagFormat::Ros1       ? "ROS1 bag"
                                              : GetParam() == BagFormat::Ros2Mcap ? "(mcap)"
                                                                                  : "(sqlite3)"),
            std::string::npos)
      << padded.conventions().front();
  ASSERT_EQ(padded.size(), 1u);
  EXPECT_DOUBLE_EQ(padded.info(0).timestamp, 100.0);
  EXPECT_FALSE(padded.hasGroundTruth());
  EXPECT_EQ(padded.scanHeader(0).points, 3u);
  const Frame p = padded.load(0);
  ASSERT_EQ(p.cloud.size(), 2u);
  EXPECT_EQ(p.dropped_nonfinite, 1u);
  EXPECT_EQ(p.cloud.points[1], Eigen::Vector3f(4, 5, 6));
  EXPECT_FLOAT_EQ(p.cloud.intensity[0], 0.5f);
  EXPECT_FALSE(p.cloud.hasTime());

  const Frame w = Recording::open(bag, {"/wide", ""}).load(0);
  ASSERT_EQ(w.cloud.size(), 1u);
  EXPECT_EQ(w.cloud.points[0], Eigen::Vector3f(1.5f, -2.25f, 3.125f));
  EXPECT_FLOAT_EQ(w.cloud.intensity[0], 100.f);
  ASSERT_TRUE(w.cloud.hasTime());
  EXPECT_NEAR(w.cloud.time[0], 0.05, 1e-7);

  const Recording organized_recording = Recording::open(bag, {"/organized", ""});
  EXPECT_TRUE(organized_recording.scanHeader(0).has_time);
  const Frame o = organized_recording.load(0);
  ASSERT_EQ(o.cloud.size(), 4u);
  EXPECT_EQ(o.cloud.points[2], Eigen::Vector3f(7, 8, 9));  // the second row, after the row padding
  EXPECT_EQ(o.cloud.points[3], Eigen::Vector3f(10, 11, 12));
  EXPECT_NEAR(o.cloud.time[3], 0.04, 1e-5);  // absolute time less the stamp
}

TEST_P(Bags, GroundTruthIsInterpolatedAtTheScansAndMovedToTheLidar) {
  const fs::path dir = test::scratchDir();
  const json points = json::array({json::array({1, 2, 3, 0})});
  json messages = json::array({transforms("/tf_static", 10.0, "base_link", "lidar", {1, 0, 2}, 90),
                               odometry("/odom", 10.0, "base_link", {0, 0, 0}, 0),
                               odometry("/odom", 10.2, "base_link", {2, 0, 0}, 20)});
  for (double stamp : {10.0, 10.1, 10.2, 10.9})
    messages.push_back(cloud("/points", stamp, "lidar", xyzIntensityFields(), 20, points));
  const fs::path bag = writeBag(GetParam(), dir, "gt", messages);

  const Recording rec = Recording::open(bag);
  ASSERT_EQ(rec.size(), 4u);
  const Pose mount = yawPose(1, 0, 2, 90);
  ASSERT_TRUE(rec.info(0).ground_truth && rec.info(1).ground_truth && rec.info(2).ground_truth);
  expectPoseNear(*rec.info(0).ground_truth, mount);
  // Half way: base_link at (1, 0, 0) with yaw 10 degrees.
  expectPoseNear(*rec.info(1).ground_truth, yawPose(1, 0, 0, 10) * mount);
  expectPoseNear(*rec.info(2).ground_truth, yawPose(2, 0, 0, 20) * mount);
  EXPECT_FALSE(rec.info(3).ground_truth) << "0.7 s after the last pose";
  EXPECT_FALSE(rec.hasGroundTruth());
  std::string conventions;
  for (const std::string& c : rec.conventions()) conventions += c + "\n";
  EXPECT_NE(conventions.find("3 of 4 scans"), std::string::npos) << conventions;
  EXPECT_NE(conventions.find("'lidar' in 'base_link'"), std::string::npos) << conventions;
}

TEST_P(Bags, CarlaRosBridgeTopicsByDefaultAndTheMountFromAFixedTf) {
  const fs::path dir = test::scratchDir();
  const json points = json::array({json::array({1, 2, 3, 0})});
  json messages = json::array();
  for (int i = 0; i < 3; ++i) {
    const double stamp = 5 + 0.1 * i;
    messages.push_back(odometry("/carla/ego_vehicle/odometry", stamp, "ego_vehicle", {i * 1.0, 0, 0}, 0));
    // /tf: the vehicle moves, the LIDAR's mount on it does not.
    messages.push_back(transforms("/tf", stamp, "map", "ego_vehicle", {i * 1.0, 0, 0}, 0));
    messages.push_back(transforms("/tf", stamp, "ego_vehicle", "ego_vehicle/lidar", {0, 0, 2.4}, 0));
    messages.push_back(cloud("/carla/ego_vehicle/lidar", stamp, "ego_vehicle/lidar", xyzIntensityFields(), 20, points));
    messages.push_back(
        cloud("/carla/ego_vehicle/semantic_lidar", stamp, "ego_vehicle/lidar", xyzIntensityFields(), 20, points));
    messages.push_back({{"type", "pose"},
                        {"topic", "/other_pose"},
                        {"stamp", stamp},
                        {"frame_id", "map"},
                        {"position", {0, 0, 0}},
                        {"orientation", {0, 0, 0, 1}}});
  }
  const fs::path bag = writeBag(GetParam(), dir, "carla", messages, "bz2");
  const Recording rec = Recording::open(bag);
  ASSERT_EQ(rec.size(), 3u);
  ASSERT_TRUE(rec.hasGroundTruth());
  expectPoseNear(*rec.info(2).ground_truth, yawPose(2, 0, 2.4, 0));

  // The same ground truth from /tf: the vehicle in the map, the LIDAR's mount on it.
  const Recording from_tf = Recording::open(bag, {"", "", "map,ego_vehicle"});
  ASSERT_TRUE(from_tf.hasGroundTruth());
  expectPoseNear(*from_tf.info(2).ground_truth, yawPose(2, 0, 2.4, 0));
  expectErrorMentions(errorOf([&] {
                        Recording::open(bag, {"", "", "map,nowhere"});
                      }),
                      {bag.string(), "no transform from 'map' to 'nowhere'", "'ego_vehicle' -> 'ego_vehicle/lidar'"});
  expectErrorMentions(errorOf([&] { Recording::open(bag, {"", "/other_pose", "map,ego_vehicle"}); }), {"not both"});
  expectErrorMentions(errorOf([&] { Recording::open(bag, {"", "", "map"}); }), {"PARENT,CHILD"});

  // A PoseStamped topic is the sensor's own pose.
  const Recording other = Recording::open(bag, {"", "/other_pose"});
  ASSERT_TRUE(other.hasGroundTruth());
  expectPoseNear(*other.info(1).ground_truth, Pose::Identity());
}

TEST_P(Bags, BadBagsAreRejectedNamingTheFileAndTopic) {
  const fs::path dir = test::scratchDir();
  const json points = twoPoints();
  json messages = scansOnPoints(40, points);
  messages.push_back(odometry("/odom", 1.0, "base_link", {0, 0, 0}, 0));
  const fs::path good = writeBag(GetParam(), dir, "good", messages);

  // No transform from the pose's frame to the scans'.
  expectErrorMentions(errorOf([&] { Recording::open(good); }),
                      {good.string(), "/odom", "'base_link'", "'lidar'", "/tf_static"});
  expectErrorMentions(errorOf([&] { Recording::open(good, {"/nope", ""}); }), {good.string(), "/nope", "/points"});
  expectErrorMentions(errorOf([&] { Recording::open(good, {"/odom", ""}); }), {"/odom", "nav_msgs/Odometry"});
  expectErrorMentions(errorOf([&] { Recording::open(good, {"", "/points"}); }), {"/points", "not nav_msgs/Odometry"});

  const auto malformed = [&](const std::string& name, json c) {
    return writeBag(GetParam(), dir, name, json::array({c}));
  };
  json short_step = cloud("/points", 1, "lidar", xyzIntensityFields(), 16, points);  // intensity at 16..20
  expectErrorMentions(errorOf([&] { Recording::open(malformed("short_step", short_step)); }),
                      {"short_step", "/points, scan 0", "'intensity'", "point_step 16"});
  json cut = cloud("/points", 1, "lidar", xyzIntensityFields(), 20, points);
  cut["data_length"] = 30;
  expectErrorMentions(errorOf([&] { Recording::open(malformed("cut", cut)); }),
                      {"cut", "/points, scan 0", "data holds 30 bytes", "row_step 40"});
  json long_rows = cloud("/points", 1, "lidar", xyzIntensityFields(), 20, points);
  long_rows["row_step"] = 30;
  long_rows["data_length"] = 30;
  expectErrorMentions(errorOf([&] { Recording::open(malformed("long_rows", long_rows)); }),
                      {"long_rows", "row_step 30 is shorter than width 2 x point_step 20"});
  const json byte_fields = json::array({field("x", 0, kUint8), field("y", 1, kUint8), field("z", 2, kUint8)});
  expectErrorMentions(errorOf([&] {
                        Recording::open(malformed("bytes", cloud("/points", 1, "lidar", byte_fields, 3,
                                                                 json::array({json::array({1, 2, 3})}))));
                      }),
                      {"bytes", "field 'x' is uint8, expected float32 or float64"});
  json all_nan = cloud("/points", 1, "lidar", xyzIntensityFields(), 20, json::array({json::array({nullptr, 0, 0, 0})}));
  const Recording nan_recording = Recording::open(malformed("nan", all_nan));
  expectErrorMentions(errorOf([&] { nan_recording.load(0); }), {"nan", "/points, scan 0", "no finite point"});
}

// A ROS1 bag with its uncompressed chunks compressed (bz2 or lz4), every position that
// names a record (the bag header's index_pos, the chunk infos' chunk_pos) moved with it.
std::string withCompressedChunks(const std::string& bag, const std::string& compression) {
  struct Record {
    std::map<std::string, std::string> fields;
    std::string data;
  };
  auto uint32At = [&](std::size_t at) {
    std::uint32_t value = 0;
    std::memcpy(&value, bag.data() + at, 4);
    return value;
  };
  std::vector<Record> records;
  std::map<std::uint64_t, std::uint64_t> moved;  // old record position -> new
  std::uint64_t position = 13;                   // after "#ROSBAG V2.0\n"
  for (std::size_t at = 13; at < bag.size();) {
    Record record;
    const std::uint32_t header_size = uint32At(at);
    for (std::size_t f = at + 4; f < at + 4 + header_size;) {
      const std::string field = bag.substr(f + 4, uint32At(f));
      const std::size_t equals = field.find('=');
      record.fields[field.substr(0, equals)] = field.substr(equals + 1);
      f += 4 + field.size();
    }
    const std::size_t data_at = at + 4 + header_size;
    record.data = bag.substr(data_at + 4, uint32At(data_at));
    if (record.fields["op"] == std::string(1, '\x05') && record.fields["compression"] == "none") {
      std::string packed(record.data.size() * 2 + 1024, '\0');
      unsigned int packed_size = static_cast<unsigned int>(packed.size());
      const int status =
          compression == "bz2"
              ? BZ2_bzBuffToBuffCompress(packed.data(), &packed_size, record.data.data(),
                                         static_cast<unsigned int>(record.data.size()), 9, 0, 30)
              : roslz4_buffToBuffCompress(record.data.data(), static_cast<unsigned int>(record.data.size()),
                                          packed.data(), &packed_size, 6);
      EXPECT_EQ(status, 0) << compression;
      record.data = packed.substr(0, packed_size);
      record.fields["compression"] = compression;
    }
    std::size_t header_bytes = 0;
    for (const auto& [name, value] : record.fields) header_bytes += 4 + name.size() + 1 + value.size();
    moved[at] = position;
    position += 4 + header_bytes + 4 + record.data.size();
    records.push_back(std::move(record));
    at = data_at + 4 + uint32At(data_at);
  }
  auto appendUint32 = [](std::string& out, std::size_t value) {
    const auto v = static_cast<std::uint32_t>(value);
    out.append(reinterpret_cast<const char*>(&v), 4);
  };
  std::string out = bag.substr(0, 13);
  for (Record& record : records) {
    for (const char* name : {"index_pos", "chunk_pos"}) {
      const auto named = record.fields.find(name);
      if (named == record.fields.end()) continue;
      std::uint64_t target = 0;
      std::memcpy(&target, named->second.data(), 8);
      if (target != 0) target = moved.at(target);
      named->second.assign(reinterpret_cast<const char*>(&target), 8);
    }
    std::string header;
    for (const auto& [name, value] : record.fields) {
      appendUint32(header, name.size() + 1 + value.size());
      header += name + "=" + value;
    }
    appendUint32(out, header.size());
    out += header;
    appendUint32(out, record.data.size());
    out += record.data;
  }
  return out;
}

// rosbag_storage reads the records inside a compressed chunk as unchecked as those of an
// uncompressed one: they are checked the same way. A bag the fuzzer made, whose chunk
// holds a damaged record, is refused with the same reason when its chunks are compressed
// (without the check, rosbag_storage reads past the record's header).
TEST(Ros1Bag, RecordsInsideCompressedChunksAreChecked) {
  const fs::path dir = test::scratchDir();
  const fs::path seed =
      fs::path(LIDARLOC_TEST_SOURCE_DIR) / "fuzz/seeds/ros1_bag/index-entry-inside-a-chunk-record.bag";
  const std::string damaged = readText(seed);
  const std::string seed_error = errorOf([&] { Recording::open(seed); });
  const std::string reason = seed_error.substr(std::min(seed_error.size(), seed.string().size() + 2));
  ASSERT_NE(reason.find("damaged ROS1 bag"), std::string::npos) << seed_error;
  const fs::path good = writeBag(BagFormat::Ros1, dir, "good", scansOnPoints(40, twoPoints()));
  for (const std::string compression : {"bz2", "lz4"}) {
    const fs::path repacked = dir / ("good_" + compression + ".bag");
    std::ofstream(repacked, std::ios::binary) << withCompressedChunks(readText(good), compression);
    EXPECT_EQ(Recording::open(repacked).size(), 40u) << compression << ": the repacked bag itself reads";

    const fs::path bag = dir / ("damaged_" + compression + ".bag");
    std::ofstream(bag, std::ios::binary) << withCompressedChunks(damaged, compression);
    expectErrorMentions(errorOf([&] { Recording::open(bag); }), {bag.string(), reason});
  }
  // Compressed bytes that bz2 finds damaged (its blocks carry a CRC).
  std::string bz2 = withCompressedChunks(readText(good), "bz2");
  const std::size_t stream = bz2.find("BZh9");
  ASSERT_NE(stream, std::string::npos);
  bz2[stream + 40] = static_cast<char>(bz2[stream + 40] ^ 0x5A);
  const fs::path broken = dir / "broken_bz2.bag";
  std::ofstream(broken, std::ios::binary) << bz2;
  expectErrorMentions(errorOf([&] { Recording::open(broken); }), {broken.string(), "bz2 chunk", "does not decompress"});
}

TEST(Ros1Bag, DamagedBagsAreRejectedNamingTheFile) {
  const fs::path dir = test::scratchDir();
  const json points = twoPoints();
  json messages = scansOnPoints(40, points);
  const fs::path good = writeBag(BagFormat::Ros1, dir, "good", messages);

  // Cut in half: the index at the end is gone.
  const std::string bytes = readText(good);
  const fs::path truncated = dir / "truncated.bag";
  std::ofstream(truncated, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  expectErrorMentions(errorOf([&] { Recording::open(truncated); }), {truncated.string()});

  // A chunk compressed with a method ROS1 does not have.
  const fs::path lz4 = writeBag(BagFormat::Ros1, dir, "lz4", messages, "lz4");
  std::string lz4_bytes = readText(lz4);
  const std::size_t compression = lz4_bytes.find("compression=lz4");
  ASSERT_NE(compression, std::string::npos);
  lz4_bytes.replace(compression, 15, "compression=zzz");
  const fs::path unknown = dir / "unknown_compression.bag";
  std::ofstream(unknown, std::ios::binary) << lz4_bytes;
  expectErrorMentions(errorOf([&] { Recording::open(unknown); }), {unknown.string(), "/points", "compression: zzz"});

  const fs::path not_a_bag = dir / "old.bag";
  std::ofstream(not_a_bag) << "#ROSRECORD V1.2\n";
  expectErrorMentions(errorOf([&] { Recording::open(not_a_bag); }), {not_a_bag.string(), "not a ROS1 bag"});
}

TEST(Ros2Bag, DamagedAndUnreadableBagsOfBothStoragesAreRejectedNamingTheFile) {
  const fs::path dir = test::scratchDir();
  const json messages = scansOnPoints(40, twoPoints());
  const fs::path good = writeBag(BagFormat::Ros2Sqlite, dir, "good", messages);
  const fs::path db3 = good / "good_0.db3";
  ASSERT_TRUE(fs::exists(db3));
  EXPECT_EQ(Recording::open(db3).size(), 40u) << "a .db3 file alone is a bag too";

  // Cut in half: SQLite finds the database damaged.
  const std::string bytes = readText(db3);
  const fs::path truncated = dir / "truncated.db3";
  std::ofstream(truncated, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  expectErrorMentions(errorOf([&] {
                        const Recording r = Recording::open(truncated);
                        for (std::size_t i = 0; i < r.size(); ++i) r.load(i);
                      }),
                      {truncated.string()});
  // Databases made by the sqlite3 tool (tests/fuzz/seeds/db3): tables that are recursive
  // views (whose queries never end), a table without rosbag2's columns. Refused at once,
  // naming the file; a trigger (never run by a reader) is harmless.
  const fs::path seeds = fs::path(LIDARLOC_TEST_SOURCE_DIR) / "fuzz/seeds/db3";
  for (const std::pair<std::string, std::string>& refused : std::vector<std::pair<std::string, std::string>>{
           {"messages-recursive-view.db3", "'messages' is a view, not a table"},
           {"topics-recursive-view.db3", "'topics' is a view, not a table"},
           {"messages-without-data.db3", "table 'messages' has no column 'data'"}}) {
    const fs::path file = seeds / refused.first;
    expectErrorMentions(errorOf([&] { Recording::open(file); }), {refused.first, refused.second});
  }
  EXPECT_EQ(Recording::open(seeds / "trigger.db3").size(), 40u);

  const fs::path not_sqlite = dir / "text.db3";
  std::ofstream(not_sqlite) << "not a database\n";
  expectErrorMentions(errorOf([&] { Recording::open(not_sqlite); }), {not_sqlite.string(), "not a ROS2 bag database"});

  json other = cloud("/points", 1, "lidar", xyzIntensityFields(), 20, json::array({json::array({1, 2, 3, 0})}));
  other["serialization_format"] = "json";
  const fs::path json_bag = writeBag(BagFormat::Ros2Sqlite, dir, "json_serialized", json::array({other}));
  expectErrorMentions(errorOf([&] { Recording::open(json_bag); }), {json_bag.string(), "/points", "'json', not cdr"});
  const fs::path json_mcap = writeBag(BagFormat::Ros2Mcap, dir, "json_mcap", json::array({other}));
  expectErrorMentions(errorOf([&] { Recording::open(json_mcap); }), {json_mcap.string(), "/points", "'json', not cdr"});

  // MCAP: an .mcap file alone, cut short, a chunk of unknown compression, no MCAP at all.
  const fs::path lz4 = writeBag(BagFormat::Ros2Mcap, dir, "lz4", messages, "lz4");
  const fs::path mcap = lz4 / "lz4_0.mcap";
  EXPECT_EQ(Recording::open(mcap).size(), 40u);
  std::string mcap_bytes = readText(mcap);
  const fs::path cut = dir / "cut.mcap";
  std::ofstream(cut, std::ios::binary) << mcap_bytes.substr(0, mcap_bytes.size() / 2);
  expectErrorMentions(errorOf([&] { Recording::open(cut); }), {cut.string(), "damaged MCAP file"});
  const std::size_t compression = mcap_bytes.find("\x03\0\0\0lz4");
  ASSERT_NE(compression, std::string::npos);
  mcap_bytes.replace(compression + 4, 3, "lzz");
  const fs::path unknown = dir / "unknown_compression.mcap";
  std::ofstream(unknown, std::ios::binary) << mcap_bytes;
  expectErrorMentions(errorOf([&] { Recording::open(unknown); }), {unknown.string(), "unknown compression 'lzz'"});
  // A chunk that claims 700 MB, within 1024 times its ~1 MB of random (incompressible)
  // points: refused by the fixed ceiling before anything is allocated.
  json random_points = json::array();
  std::mt19937 random(7);
  std::uniform_real_distribution<double> uniform(-50, 50);
  for (int i = 0; i < 60000; ++i)
    random_points.push_back(json::array({uniform(random), uniform(random), uniform(random), uniform(random)}));
  const fs::path large = writeBag(BagFormat::Ros2Mcap, dir, "large", scansOnPoints(1, random_points), "lz4");
  std::string large_bytes = readText(large / "large_0.mcap");
  const std::size_t large_compression = large_bytes.find("\x03\0\0\0lz4");
  ASSERT_NE(large_compression, std::string::npos);
  std::uint64_t compressed_size = 0, claimed = std::uint64_t{700} << 20;
  std::memcpy(&compressed_size, large_bytes.data() + large_compression + 7, 8);
  ASSERT_GT(compressed_size * 1024, claimed) << "the chunk is too small to test the ceiling apart from the ratio";
  large_bytes.replace(large_compression - 12, 8, reinterpret_cast<const char*>(&claimed), 8);
  const fs::path claims = dir / "claims_700_mb.mcap";
  std::ofstream(claims, std::ios::binary) << large_bytes;
  expectErrorMentions(errorOf([&] { Recording::open(claims); }), {claims.string(), "claims to expand 734003200"});

  const fs::path not_mcap = dir / "text.mcap";
  std::ofstream(not_mcap) << "not an mcap file\n";
  expectErrorMentions(errorOf([&] { Recording::open(not_mcap); }), {not_mcap.string(), "no MCAP magic"});
  const fs::path empty = dir / "empty_bag";
  fs::create_directories(empty);
  std::ofstream(empty / "metadata.yaml") << "rosbag2_bagfile_information:\n";
  expectErrorMentions(errorOf([&] { Recording::open(empty); }), {empty.string(), "without .db3"});
}

// The shared MulRan keyframes as a bag (clouds copied from the PCD files, poses as
// nav_msgs/Odometry of a base frame with the LIDAR mounted on /tf_static) give the
// same registration and metrics as the folder.
TEST_P(BagsCli, MulranBagGivesTheFolderResults) {
  LIDARLOC_REQUIRE_SHARED(mulran, "mulran-kaist03");
  const fs::path dir = test::scratchDir();
  std::vector<fs::path> scans;
  for (const auto& entry : fs::directory_iterator(mulran / "scans")) scans.push_back(entry.path());
  std::sort(scans.begin(), scans.end());
  const std::vector<Pose> poses = readKittiPoses(mulran / "poses.txt");
  const std::vector<double> times = readTimes(mulran / "times.txt");
  ASSERT_EQ(scans.size(), poses.size());
  ASSERT_EQ(scans.size(), times.size());
  const Pose mount = makePose(Eigen::Vector3d(0.3, -0.1, 1.9), RollPitchYaw{0.01, -0.02, M_PI});
  const Eigen::Quaterniond q(mount.rotation());
  json messages =
      json::array({{{"type", "tf"},
                    {"topic", "/tf_static"},
                    {"stamp", times.front()},
                    {"transforms", json::array({json::array({"base_link", "os1_lidar", json::array({0.3, -0.1, 1.9}),
                                                             json::array({q.x(), q.y(), q.z(), q.w()})})})}}});
  for (std::size_t i = 0; i < scans.size(); ++i) {
    json c = cloud("/os1_cloud_node/points", times[i], "os1_lidar", xyzIntensityFields(), 16, json::array());
    c.erase("points");
    c["fields"] = json::array(
        {field("x", 0, kFloat32), field("y", 4, kFloat32), field("z", 8, kFloat32), field("intensity", 12, kFloat32)});
    c["pcd"] = scans[i].string();
    messages.push_back(c);
    const Pose base = poses[i] * mount.inverse();
    const Eigen::Quaterniond r(base.rotation());
    messages.push_back({{"type", "odometry"},
                        {"topic", "/odom"},
                        {"stamp", times[i]},
                        {"frame_id", "map"},
                        {"child_frame_id", "base_link"},
                        {"position", {base.translation().x(), base.translation().y(), base.translation().z()}},
                        {"orientation", {r.x(), r.y(), r.z(), r.w()}}});
  }
  const fs::path bag = writeBag(GetParam(), dir, "mulran", messages, "lz4");

  ASSERT_EQ(test::runCli("run " + mulran.string() + " -m lidarloc --out " + (dir / "folder").string(), dir / "run1"), 0)
      << readText(dir / "run1.err");
  ASSERT_EQ(test::runCli("run " + bag.string() + " -m lidarloc --out " + (dir / "bag").string(), dir / "run2"), 0)
      << readText(dir / "run2.err");
  const std::vector<Pose> from_folder = readKittiPoses(dir / "folder/lidarloc/poses_kitti.txt");
  const std::vector<Pose> from_bag = readKittiPoses(dir / "bag/lidarloc/poses_kitti.txt");
  ASSERT_EQ(from_folder.size(), from_bag.size());
  for (std::size_t i = 0; i < from_bag.size(); ++i) expectPoseNear(from_bag[i], from_folder[i], 1e-5);

  // The same metrics, each against its own ground truth.
  const std::string eval = " --segments 20,40 --out ";
  ASSERT_EQ(test::runCli("eval " + (dir / "folder").string() + " --gt " + mulran.string() + eval +
                             (dir / "eval_folder").string(),
                         dir / "eval1"),
            0)
      << readText(dir / "eval1.err");
  ASSERT_EQ(
      test::runCli("eval " + (dir / "bag").string() + " --gt " + bag.string() + eval + (dir / "eval_bag").string(),
                   dir / "eval2"),
      0)
      << readText(dir / "eval2.err");
  // Every row but the measured rate and the drift's rotation: the folder's drift reads
  // poses.txt's own matrices (rotations ~1e-6 from exact), the bag's its quaternions.
  const auto row = [](const std::string& text, const std::string& label) {
    const std::size_t at = text.find("\n" + label + ",");
    return at == std::string::npos ? std::string() : text.substr(at + 1, text.find('\n', at + 1) - at - 1);
  };
  const auto metrics = [&](const std::string& csv) {
    std::string text = csv;
    for (const char* label : {"Hz", "KITTI drift rotation"})
      if (const std::string r = row(text, label); !r.empty()) text.erase(text.find(r), r.size() + 1);
    return text;
  };
  const std::string bag_metrics = readText(dir / "eval_bag/metrics.csv");
  const std::string folder_metrics = readText(dir / "eval_folder/metrics.csv");
  EXPECT_NE(bag_metrics.find("ATE RMSE"), std::string::npos);
  EXPECT_EQ(metrics(bag_metrics), metrics(folder_metrics));
  const auto drift_rotation = [&](const std::string& csv) {
    const std::string r = row(csv, "KITTI drift rotation");
    return r.empty() ? 0.0 : std::stod(r.substr(r.rfind(',') + 1));
  };
  EXPECT_GT(drift_rotation(bag_metrics), 0);
  EXPECT_NEAR(drift_rotation(bag_metrics), drift_rotation(folder_metrics), 2e-3 * drift_rotation(folder_metrics));
}

std::string formatName(const ::testing::TestParamInfo<BagFormat>& info) {
  switch (info.param) {
    case BagFormat::Ros1:
      return "Ros1";
    case BagFormat::Ros2Sqlite:
      return "Ros2Sqlite";
    case BagFormat::Ros2Mcap:
      return "Ros2Mcap";
  }
  return "?";
}
const auto kFormats = ::testing::Values(BagFormat::Ros1, BagFormat::Ros2Sqlite, BagFormat::Ros2Mcap);
INSTANTIATE_TEST_SUITE_P(Formats, Bags, kFormats, formatName);
INSTANTIATE_TEST_SUITE_P(Formats, BagsCli, kFormats, formatName);
