#include "pipeline/recording/ros2_bag.h"

#include <sqlite3.h>

#include <algorithm>
#include <memory>
#include <mutex>
#include <vector>

#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "pipeline/common/inputs.h"
#include "pipeline/recording/bag_recording.h"
#include "pipeline/recording/mcap_bag.h"
#include "pipeline/recording/ros2_messages.h"

namespace lidarloc {
namespace fs = std::filesystem;
namespace {

using bag::Bytes;
using bag::MessageKey;

// A ROS2 bag has a handful of topics; its messages are no larger than a chunk of any
// other bag.
constexpr std::size_t kMaxTopics = 10000;

// What rosbag2 creates (rosbag2_storage_default_plugins, sqlite3 storage): two real
// tables with at least these columns.
const std::vector<std::pair<const char*, std::vector<const char*>>> kRequiredTables = {
    {"topics", {"id", "name", "type", "serialization_format"}},
    {"messages", {"id", "topic_id", "timestamp", "data"}},
};

// Every statement of db is bounded: strings and blobs to kMaxDecompressedBytes, SQLite's
// own memory to 768 MB, and a query stops when the user interrupts (Ctrl-C, SIGTERM).
void bound(sqlite3* db) {
  sqlite3_limit(db, SQLITE_LIMIT_LENGTH, static_cast<int>(kMaxDecompressedBytes));
  sqlite3_hard_heap_limit64(std::int64_t{768} << 20);
  sqlite3_progress_handler(
      db, 10000, [](void*) { return interruptRequested() ? 1 : 0; }, nullptr);
}

class Statement {
 public:
  Statement(sqlite3* db, const char* sql, const fs::path& file) : file_(file) {
    if (sqlite3_prepare_v2(db, sql, -1, &statement_, nullptr) != SQLITE_OK)
      throw InputError(file, std::string("not a ROS2 bag database: ") + sqlite3_errmsg(db));
  }
  ~Statement() { sqlite3_finalize(statement_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  void bind(int index, const std::string& text) {
    sqlite3_bind_text(statement_, index, text.c_str(), static_cast<int>(text.size()), SQLITE_TRANSIENT);
  }
  void bind(int index, std::int64_t value) { sqlite3_bind_int64(statement_, index, value); }
  // Next row; false at the end. Errors (a damaged file) name the file; an interrupt
  // (the progress handler below) throws Interrupted.
  bool step() {
    const int rc = sqlite3_step(statement_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throwIfInterrupted();
    throw InputError(file_, std::string("damaged ROS2 bag database: ") + sqlite3_errmsg(sqlite3_db_handle(statement_)));
  }
  std::int64_t integer(int column) const { return sqlite3_column_int64(statement_, column); }
  std::string text(int column) const {
    const unsigned char* t = sqlite3_column_text(statement_, column);
    return t ? reinterpret_cast<const char*>(t) : "";
  }
  Bytes blob(int column) const {
    const auto* data = static_cast<const std::uint8_t*>(sqlite3_column_blob(statement_, column));
    return Bytes(data, data + sqlite3_column_bytes(statement_, column));
  }

 private:
  sqlite3_stmt* statement_ = nullptr;
  fs::path file_;
};

// The tables a bag is read from are real tables (not views, whose queries may never end,
// nor virtual tables) with rosbag2's columns; anything else is refused, naming the file.
void checkSchema(sqlite3* db, const fs::path& file) {
  for (const auto& [table, columns] : kRequiredTables) {
    Statement kind(db, "SELECT type, sql FROM sqlite_master WHERE name = ?1 COLLATE NOCASE", file);
    kind.bind(1, std::string(table));
    if (!kind.step()) throw InputError(file, std::string("not a ROS2 bag database: no table '") + table + "'");
    const std::string type = kind.text(0), sql = kind.text(1);
    if (type != "table" || sql.rfind("CREATE VIRTUAL", 0) == 0)
      throw InputError(file, std::string("not a ROS2 bag database: '") + table + "' is a " +
                                 (type == "table" ? "virtual table" : type) + ", not a table");
    Statement info(db, "SELECT name FROM pragma_table_info(?1)", file);
    info.bind(1, std::string(table));
    std::vector<std::string> present;
    while (info.step()) present.push_back(info.text(0));
    for (const char* column : columns)
      if (std::find(present.begin(), present.end(), column) == present.end())
        throw InputError(file,
                         std::string("not a ROS2 bag database: table '") + table + "' has no column '" + column + "'");
  }
}

// A ROS2 bag of .db3 files (split bags: in the order of their first message). One
// lock serialises the reads of all threads.
class Db3Bag final : public ros2::CdrMessageBag {
 public:
  Db3Bag(fs::path path, std::vector<fs::path> files) : path_(std::move(path)) {
    for (const fs::path& file : files) {
      requireRegularFile(file);
      sqlite3* db = nullptr;
      const int rc = sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
      files_.push_back({file, Database(db, sqlite3_close)});
      if (rc != SQLITE_OK) throw InputError(file, std::string("cannot open as SQLite: ") + sqlite3_errmsg(db));
      bound(db);
      checkSchema(db, file);
    }
    for (File& f : files_) {
      Statement s(f.db.get(), "SELECT MIN(timestamp) FROM messages", f.path);
      f.first_time = s.step() ? s.integer(0) : 0;
      Statement topics(f.db.get(), "SELECT name, type, serialization_format FROM topics LIMIT ?1", f.path);
      topics.bind(1, std::int64_t{kMaxTopics + 1});
      std::size_t rows = 0;
      while (topics.step()) {
        if (++rows > kMaxTopics)
          throw InputError(f.path, "more than " + std::to_string(kMaxTopics) + " topics: not a ROS2 bag");
        topics_[topics.text(0)] = ros2::ros1TypeName(topics.text(1));
        if (topics.text(2) != "cdr") non_cdr_[topics.text(0)] = topics.text(2);
      }
    }
    std::stable_sort(files_.begin(), files_.end(),
                     [](const File& a, const File& b) { return a.first_time < b.first_time; });
  }
  const fs::path& path() const override { return path_; }
  std::string formatName() const override { return "ROS2 bag (sqlite3)"; }
  std::map<std::string, std::string> topics() const override { return topics_; }

  void forEach(const std::string& topic, const Visitor& visit) const override {
    checkCdr(topic);
    std::lock_guard<std::mutex> lock(mutex_);
    for (std::size_t i = 0; i < files_.size(); ++i) {
      Statement s(files_[i].db.get(),
                  "SELECT m.id, m.data FROM messages m JOIN topics t ON m.topic_id = t.id WHERE t.name = ?1 "
                  "ORDER BY m.timestamp, m.id",
                  files_[i].path);
      s.bind(1, topic);
      while (s.step()) {
        throwIfInterrupted();
        if (!visit(MessageKey{static_cast<std::int64_t>(i), s.integer(0)}, s.blob(1))) return;
      }
    }
  }

  Bytes read(const std::string& topic, const MessageKey& key) const override {
    std::lock_guard<std::mutex> lock(mutex_);
    const File& file = files_.at(static_cast<std::size_t>(key.primary));
    Statement s(file.db.get(), "SELECT data FROM messages WHERE id = ?1", file.path);
    s.bind(1, key.secondary);
    if (!s.step()) throw InputError(file.path, topic + ": a message is no longer in the bag");
    return s.blob(0);
  }

 private:
  void checkCdr(const std::string& topic) const {
    const auto it = non_cdr_.find(topic);
    if (it != non_cdr_.end())
      throw InputError(path_, "topic " + topic + " is serialized as '" + it->second + "', not cdr");
  }

  using Database = std::unique_ptr<sqlite3, int (*)(sqlite3*)>;
  struct File {
    fs::path path;
    Database db;
    std::int64_t first_time = 0;
  };
  fs::path path_;
  std::vector<File> files_;
  std::map<std::string, std::string> topics_;
  std::map<std::string, std::string> non_cdr_;
  mutable std::mutex mutex_;
};

std::vector<fs::path> filesWithExtension(const fs::path& dir, const std::string& extension) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.is_regular_file() && entry.path().extension() == extension) files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

bool isRos2Bag(const fs::path& path) {
  if (fs::is_directory(path)) return fs::exists(path / "metadata.yaml");
  const std::string ext = path.extension().string();
  return fs::is_regular_file(path) && (ext == ".db3" || ext == ".mcap");
}

Recording openRos2Bag(const fs::path& path, const RecordingOptions& options) {
  std::vector<fs::path> db3 = {path};
  bool mcap = path.extension() == ".mcap";
  if (fs::is_directory(path)) {
    db3 = filesWithExtension(path, ".db3");
    mcap = db3.empty() && !filesWithExtension(path, ".mcap").empty();
    if (db3.empty() && !mcap) throw InputError(path, "ROS2 bag folder without .db3 or .mcap files");
  }
  if (mcap) {
    const std::vector<fs::path> files = fs::is_directory(path) ? filesWithExtension(path, ".mcap") : std::vector{path};
    if (files.size() != 1)
      throw InputError(path,
                       "holds " + std::to_string(files.size()) + " .mcap files; split MCAP bags are not read yet");
    return bag::openBagRecording(openMcapBag(files.front(), path), Layout::Ros2Bag, options);
  }
  return bag::openBagRecording(std::make_shared<const Db3Bag>(path, std::move(db3)), Layout::Ros2Bag, options);
}

}  // namespace lidarloc
