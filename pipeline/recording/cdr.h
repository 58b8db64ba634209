#pragma once
// Reading CDR (XCDR1, plain little- or big-endian encapsulation), the serialization of
// ROS2 messages: every read checked against the message's length.
#include <cstddef>
#include <cstdint>
#include <string>

#include "pipeline/recording/pointcloud2.h"

namespace lidarloc::rosmsg {

class CdrReader {
 public:
  // Reads the 4-byte encapsulation header: CDR_BE (0x0000) or CDR_LE (0x0001).
  CdrReader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {
    if (size < 4) throw MalformedMessage("shorter than a CDR header");
    if (data[0] != 0 || data[1] > 1)
      throw MalformedMessage("not plain CDR (encapsulation " + std::to_string(data[0]) + "," + std::to_string(data[1]) +
                             ")");
    swap_ = data[1] == 0;  // big-endian data on this little-endian machine
    offset_ = 4;
  }

  template <typename T>
  T read() {
    align(sizeof(T));
    return loadValue<T>(take(sizeof(T)), swap_);
  }

  // A string: uint32 length counting its terminating NUL, then the bytes.
  std::string string() {
    const std::uint32_t length = read<std::uint32_t>();
    const char* p = reinterpret_cast<const char*>(take(length));
    return length == 0 ? std::string() : std::string(p, length - 1);
  }

  // A sequence's length, checked against what is left at min_element_bytes each.
  std::uint32_t sequenceLength(std::size_t min_element_bytes) {
    const std::uint32_t n = read<std::uint32_t>();
    if (min_element_bytes > 0 && n > remaining() / min_element_bytes)
      throw MalformedMessage("a sequence claims " + std::to_string(n) + " elements, more than the message holds");
    return n;
  }

  const std::uint8_t* bytes(std::size_t n) { return take(n); }
  std::size_t remaining() const { return size_ - offset_; }

 private:
  void align(std::size_t n) {
    const std::size_t misalignment = (offset_ - 4) % n;  // alignment counts from after the header
    if (misalignment) take(n - misalignment);
  }
  const std::uint8_t* take(std::size_t n) {
    if (n > remaining()) throw MalformedMessage("truncated: the message ends inside its data");
    const std::uint8_t* p = data_ + offset_;
    offset_ += n;
    return p;
  }

  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t offset_ = 0;
  bool swap_ = false;
};

}  // namespace lidarloc::rosmsg
