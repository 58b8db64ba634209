#pragma once
// Outputs that never look complete unless they are: everything is written under a
// temporary name beside the target and renamed into place by commit(). A failed or
// interrupted run leaves only the temporary (".partial") names, which are removed on
// destruction when possible.
#include <filesystem>
#include <string>
#include <vector>

namespace lidarloc {

// A directory written as DIR.partial-<pid> and renamed to DIR on commit().
// An existing DIR is replaced on commit.
class AtomicDirectory {
 public:
  explicit AtomicDirectory(std::filesystem::path target);
  ~AtomicDirectory();
  AtomicDirectory(const AtomicDirectory&) = delete;
  AtomicDirectory& operator=(const AtomicDirectory&) = delete;

  // Where to write now.
  const std::filesystem::path& path() const { return staging_; }
  const std::filesystem::path& target() const { return target_; }
  void commit();

 private:
  std::filesystem::path target_;
  std::filesystem::path staging_;
  bool committed_ = false;
};

// Writes text to path atomically (temporary file + rename).
void writeFileAtomically(const std::filesystem::path& path, const std::string& contents);

// Set by the CLI's SIGINT handler; long loops check it and throw Interrupted.
bool interruptRequested();
void requestInterrupt();
void throwIfInterrupted();

}  // namespace lidarloc
