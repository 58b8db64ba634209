#pragma once
// What a command reads. Every file and folder it reads is noted here by its real path
// (links resolved), so that no output of the command may be one of them or hold one
// (atomic_output.h), however the input was reached: named on the command line, found
// inside a results folder, named by a run.json, or through a symbolic link. Inputs
// are opened only when they are regular files, and text files only up to a size that
// fits their kind, so that a FIFO or a link to /dev/zero is an error naming the file.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace lidarloc {

// Notes a file or folder that this process reads (by its real path). Thread-safe.
void noteInput(const std::filesystem::path& path);
// Every input noted so far, as real paths.
std::vector<std::filesystem::path> notedInputs();

// Size limits of the text files lidarloc reads, by kind.
inline constexpr std::size_t kSmallTextBytes = std::size_t{1} << 20;    // one transform, calib.txt, a pair file
inline constexpr std::size_t kConfigTextBytes = std::size_t{16} << 20;  // --config, recording.json, run.json
inline constexpr std::size_t kTableTextBytes = std::size_t{512} << 20;  // pose files, times, frames.csv

// The most bytes one compressed block of a file (a bag's chunk) may expand to, whatever
// it claims and whatever its ratio: with the file's own bytes well under 1 GB of memory.
inline constexpr std::uint64_t kMaxDecompressedBytes = std::uint64_t{512} << 20;

// Throws InputError naming `path` unless it is, after following links, a regular file.
void requireRegularFile(const std::filesystem::path& path);
// The whole text file, noted as an input. InputError, naming the file, when it is
// missing, a folder, not a regular file (a FIFO, a device) or larger than max_bytes
// (`what` names its kind in that message).
std::string readTextFile(const std::filesystem::path& path, std::size_t max_bytes, const char* what);

}  // namespace lidarloc
