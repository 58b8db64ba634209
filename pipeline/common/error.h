#pragma once
// User-facing failures. Every error that reaches the user names the file (and line
// where it applies) and says what is wrong; the CLI turns it into a non-zero exit.
#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <string>

namespace lidarloc {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The user interrupted the command (Ctrl-C, SIGTERM); see throwIfInterrupted().
class Interrupted : public Error {
 public:
  Interrupted() : Error("interrupted") {}
};

// A part this executable was built without: the lean `lidarloc` CLI links neither PCL's
// registration methods nor the rendering layer, whose libraries take longer to load
// than its whole `--help`. Its main() runs the same command line in lidarloc-full, which
// has everything; thrown before a command writes anything.
class NotInThisExecutable : public Error {
 public:
  using Error::Error;
};

// A problem with an input file: "path:line: message" (line 0 = whole file).
class InputError : public Error {
 public:
  InputError(const std::filesystem::path& file, const std::string& message);
  InputError(const std::filesystem::path& file, std::size_t line, const std::string& message);

  const std::filesystem::path& file() const { return file_; }
  std::size_t line() const { return line_; }

 private:
  std::filesystem::path file_;
  std::size_t line_ = 0;
};

}  // namespace lidarloc
