#include "pipeline/recording/mcap_bag.h"

#include <lz4frame.h>
#include <zstd.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <mutex>
#include <optional>

#include "pipeline/common/error.h"
#include "pipeline/common/inputs.h"
#include "pipeline/recording/cdr.h"
#include "pipeline/recording/ros2_messages.h"

namespace lidarloc {
namespace fs = std::filesystem;
namespace {

using bag::Bytes;
using bag::MessageKey;

constexpr char kMagic[] = "\x89MCAP0\r\n";
constexpr std::size_t kMagicSize = 8;
enum Opcode : std::uint8_t { Header = 1, Footer, Schema, Channel, Message, Chunk, DataEnd = 0x0F };
// A chunk may expand this many times (float clouds compress 2 to 4 times), and to at
// most kMaxDecompressedBytes.
constexpr std::uint64_t kMaxChunkExpansion = 1024;

// Little-endian fields of one record, every read checked against its end.
class RecordReader {
 public:
  RecordReader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  template <typename T>
  T read() {
    return rosmsg::loadValue<T>(take(sizeof(T)), false);
  }
  std::string string() {
    const std::uint32_t n = read<std::uint32_t>();
    return std::string(reinterpret_cast<const char*>(take(n)), n);
  }
  const std::uint8_t* take(std::size_t n) {
    if (n > size_ - offset_) throw rosmsg::MalformedMessage("a record ends inside its fields");
    const std::uint8_t* p = data_ + offset_;
    offset_ += n;
    return p;
  }
  std::size_t offset() const { return offset_; }
  std::size_t remaining() const { return size_ - offset_; }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t offset_ = 0;
};

struct ChunkLocation {
  std::uint64_t records_offset = 0;  // in the file
  std::uint64_t compressed_size = 0, uncompressed_size = 0;
  std::string compression;
};

struct MessageLocation {
  std::uint64_t log_time = 0;
  std::int64_t chunk = -1;   // index into chunks_, -1: in the file itself
  std::uint64_t offset = 0;  // of the data, in the chunk's records or the file
  std::uint64_t size = 0;
};

struct ChannelInfo {
  std::string topic, type, encoding;
  std::vector<MessageLocation> messages;  // by log time once the scan is done
};

class McapBag final : public ros2::CdrMessageBag {
 public:
  McapBag(const fs::path& file, fs::path shown_as)
      : file_(file), path_(std::move(shown_as)), size_(fs::file_size(file)), in_(file, std::ios::binary) {
    if (!in_) throw InputError(file_, "cannot be opened");
    try {
      scan();
    } catch (const rosmsg::MalformedMessage& e) {
      throw InputError(file_, std::string("damaged MCAP file: ") + e.what());
    }
    for (auto& [id, channel] : channels_)
      std::stable_sort(channel.messages.begin(), channel.messages.end(),
                       [](const MessageLocation& a, const MessageLocation& b) { return a.log_time < b.log_time; });
  }

  const fs::path& path() const override { return path_; }
  std::string formatName() const override { return "ROS2 bag (mcap)"; }

  std::map<std::string, std::string> topics() const override {
    std::map<std::string, std::string> topics;
    for (const auto& [id, channel] : channels_) topics[channel.topic] = channel.type;
    return topics;
  }

  void forEach(const std::string& topic, const Visitor& visit) const override {
    for (const auto& [id, channel] : channels_) {
      if (channel.topic != topic) continue;
      if (channel.encoding != "cdr")
        throw InputError(path_, "topic " + topic + " is encoded as '" + channel.encoding + "', not cdr");
      for (std::size_t i = 0; i < channel.messages.size(); ++i)
        if (!visit(MessageKey{id, static_cast<std::int64_t>(i)},
                   read(topic, MessageKey{id, static_cast<std::int64_t>(i)})))
          return;
    }
  }

  Bytes read(const std::string&, const MessageKey& key) const override {
    const MessageLocation& m = channels_.at(static_cast<std::uint16_t>(key.primary)).messages.at(key.secondary);
    std::lock_guard<std::mutex> lock(mutex_);
    if (m.chunk < 0) return readFile(m.offset, m.size);
    const Bytes& records = chunkRecords(static_cast<std::size_t>(m.chunk));
    return Bytes(records.begin() + static_cast<std::ptrdiff_t>(m.offset),
                 records.begin() + static_cast<std::ptrdiff_t>(m.offset + m.size));
  }

 private:
  Bytes readFile(std::uint64_t offset, std::uint64_t size) const {
    if (offset > size_ || size > size_ - offset) throw InputError(file_, "a record reaches past the end of the file");
    Bytes bytes(size);
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(offset));
    in_.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size));
    if (static_cast<std::uint64_t>(in_.gcount()) != size) throw InputError(file_, "cannot be read");
    return bytes;
  }

  // The records of chunk i, decompressed; the last one is kept for the next read.
  const Bytes& chunkRecords(std::size_t i) const {
    if (cached_chunk_ == static_cast<std::int64_t>(i)) return cached_records_;
    const ChunkLocation& c = chunks_.at(i);
    Bytes compressed = readFile(c.records_offset, c.compressed_size);
    cached_chunk_ = -1;
    if (c.compression.empty()) {
      cached_records_ = std::move(compressed);
    } else {
      cached_records_.assign(c.uncompressed_size, 0);
      if (c.compression == "zstd") {
        const std::size_t n =
            ZSTD_decompress(cached_records_.data(), cached_records_.size(), compressed.data(), compressed.size());
        if (ZSTD_isError(n) || n != c.uncompressed_size)
          throw InputError(file_, std::string("a zstd chunk does not decompress: ") +
                                      (ZSTD_isError(n) ? ZSTD_getErrorName(n) : "wrong size"));
      } else if (c.compression == "lz4") {
        decompressLz4(compressed, cached_records_);
      } else {
        throw InputError(file_, "a chunk has unknown compression '" + c.compression + "' (lz4 and zstd are read)");
      }
    }
    cached_chunk_ = static_cast<std::int64_t>(i);
    return cached_records_;
  }

  void decompressLz4(const Bytes& in, Bytes& out) const {
    LZ4F_dctx* context = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&context, LZ4F_VERSION)))
      throw InputError(file_, "lz4 cannot start");
    std::size_t in_done = 0, out_done = 0;
    std::size_t status = 1;
    while (status != 0 && in_done < in.size() && out_done < out.size()) {
      std::size_t in_size = in.size() - in_done, out_size = out.size() - out_done;
      status = LZ4F_decompress(context, out.data() + out_done, &out_size, in.data() + in_done, &in_size, nullptr);
      if (LZ4F_isError(status)) {
        LZ4F_freeDecompressionContext(context);
        throw InputError(file_, std::string("an lz4 chunk does not decompress: ") + LZ4F_getErrorName(status));
      }
      if (in_size == 0 && out_size == 0) break;  // no progress: the frame is cut short
      in_done += in_size;
      out_done += out_size;
    }
    LZ4F_freeDecompressionContext(context);
    if (status != 0 || out_done != out.size())
      throw InputError(file_, "an lz4 chunk decompresses to another size than its header says");
  }

  // Records of the data section (or of one chunk): schemas, channels, messages.
  void readRecords(const std::uint8_t* data, std::size_t size, std::uint64_t base, std::int64_t chunk) {
    RecordReader records(data, size);
    while (records.remaining() > 0) {
      const auto opcode = records.read<std::uint8_t>();
      const auto length = records.read<std::uint64_t>();
      if (length > records.remaining()) throw rosmsg::MalformedMessage("a record is longer than what holds it");
      const std::uint64_t content_offset = base + records.offset();
      RecordReader r(records.take(length), length);
      if (opcode == Schema) {
        const auto id = r.read<std::uint16_t>();
        schemas_[id] = r.string();
      } else if (opcode == Channel) {
        const auto id = r.read<std::uint16_t>();
        const auto schema = r.read<std::uint16_t>();
        ChannelInfo& c = channels_[id];
        c.topic = r.string();
        c.encoding = r.string();
        const auto it = schemas_.find(schema);
        c.type = it == schemas_.end() ? "?" : ros2::ros1TypeName(it->second);
      } else if (opcode == Message) {
        const auto channel = r.read<std::uint16_t>();
        r.read<std::uint32_t>();  // sequence
        const auto log_time = r.read<std::uint64_t>();
        r.read<std::uint64_t>();  // publish time
        const auto it = channels_.find(channel);
        if (it == channels_.end()) throw rosmsg::MalformedMessage("a message of an unknown channel");
        it->second.messages.push_back({log_time, chunk, content_offset + r.offset(), r.remaining()});
      }
    }
  }

  // One pass over the file: top-level records read in place, chunks decompressed one
  // at a time.
  void scan() {
    const Bytes magic = readFile(0, kMagicSize);
    if (std::memcmp(magic.data(), kMagic, kMagicSize) != 0)
      throw rosmsg::MalformedMessage("no MCAP magic at the start");
    if (size_ < 2 * kMagicSize || std::memcmp(readFile(size_ - kMagicSize, kMagicSize).data(), kMagic, kMagicSize) != 0)
      throw rosmsg::MalformedMessage("truncated: no MCAP magic at the end");
    std::uint64_t offset = kMagicSize;
    while (offset + 9 <= size_) {
      const Bytes head = readFile(offset, 9);
      RecordReader h(head.data(), head.size());
      const auto opcode = h.read<std::uint8_t>();
      const auto length = h.read<std::uint64_t>();
      if (length > size_ - offset - 9) throw rosmsg::MalformedMessage("a record reaches past the end of the file");
      const std::uint64_t content = offset + 9;
      if (opcode == DataEnd || opcode == Footer) return;
      if (opcode == Chunk) {
        const Bytes fixed = readFile(content, std::min<std::uint64_t>(length, 36 + 4 + 64));
        RecordReader c(fixed.data(), fixed.size());
        c.read<std::uint64_t>();  // message start time
        c.read<std::uint64_t>();  // message end time
        ChunkLocation chunk;
        chunk.uncompressed_size = c.read<std::uint64_t>();
        c.read<std::uint32_t>();  // crc
        chunk.compression = c.string();
        chunk.compressed_size = c.read<std::uint64_t>();
        chunk.records_offset = content + c.offset();
        if (chunk.compressed_size > length - c.offset())
          throw rosmsg::MalformedMessage("a chunk's records reach past the chunk");
        if (chunk.uncompressed_size > kMaxDecompressedBytes ||
            chunk.uncompressed_size > kMaxChunkExpansion * std::max<std::uint64_t>(chunk.compressed_size, 1))
          throw rosmsg::MalformedMessage("a chunk claims to expand " + std::to_string(chunk.uncompressed_size) +
                                         " bytes from " + std::to_string(chunk.compressed_size));
        if (chunk.compression.empty()) chunk.uncompressed_size = chunk.compressed_size;
        chunks_.push_back(chunk);
        const Bytes& records = chunkRecords(chunks_.size() - 1);
        readRecords(records.data(), records.size(), 0, static_cast<std::int64_t>(chunks_.size() - 1));
      } else if (opcode == Schema || opcode == Channel || opcode == Message) {
        // Top-level records: the message data stays in the file.
        Bytes record = readFile(offset, 9 + (opcode == Message ? std::min<std::uint64_t>(length, 22) : length));
        if (opcode == Message) {
          if (length < 22) throw rosmsg::MalformedMessage("a message record shorter than its fields");
          RecordReader m(record.data() + 9, record.size() - 9);
          const auto channel = m.read<std::uint16_t>();
          m.read<std::uint32_t>();
          const auto log_time = m.read<std::uint64_t>();
          m.read<std::uint64_t>();
          const auto it = channels_.find(channel);
          if (it == channels_.end()) throw rosmsg::MalformedMessage("a message of an unknown channel");
          it->second.messages.push_back({log_time, -1, content + 22, length - 22});
        } else {
          readRecords(record.data(), record.size(), offset, -1);
        }
      }
      offset = content + length;
    }
    throw rosmsg::MalformedMessage("truncated: the file ends without the records that close an MCAP data section");
  }

  fs::path file_, path_;
  std::uintmax_t size_;
  std::map<std::uint16_t, std::string> schemas_;
  std::map<std::uint16_t, ChannelInfo> channels_;
  std::vector<ChunkLocation> chunks_;
  mutable std::mutex mutex_;
  mutable std::ifstream in_;
  mutable std::int64_t cached_chunk_ = -1;
  mutable Bytes cached_records_;
};

}  // namespace

std::shared_ptr<const bag::MessageBag> openMcapBag(const fs::path& path, const fs::path& shown_as) {
  return std::make_shared<const McapBag>(path, shown_as);
}

}  // namespace lidarloc
