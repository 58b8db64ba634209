#pragma once
// Outputs that never destroy what lidarloc did not write, and never look complete
// unless they are.
//
// Every output folder carries a marker, .lidarloc-output.json (command, version,
// time and the list of entries lidarloc wrote). An existing target is replaced only
// when it is empty or everything in it is listed by its marker (folders inside that
// carry a marker of their own are judged the same way). Some paths are never
// replaced, --force or not: '/', the home folder, the working folder and its
// ancestors, the command's inputs and any folder that contains one.
//
// Every path the command reads counts as an input (inputs.h: noted by real path, so
// links and other names of the same folder are seen through); `--out` is normalized
// ('..' and linked parents resolved) before anything else.
//
// Writing happens under a staging name beside the target (DIR.partial-<pid>, holding
// kStagingMarker); commit writes the marker, flushes the staging folder to disk,
// writes a journal beside the target (DIR.lidarloc-swap.json: every target of the
// commit, its staging folder and the name its old output moves aside to), renames
// the old output aside (DIR.replaced-<pid>), renames the new one in, and only then
// removes the old one and the journal. If a step fails, the old output is put back.
// If the process is killed on the way, the next command that writes DIR reads the
// journal and finishes the swap (when every new output was in place) or restores
// the old outputs, and says which; staging folders of dead processes are removed.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace lidarloc {

inline constexpr const char* kOutputMarker = ".lidarloc-output.json";
inline constexpr const char* kStagingMarker = ".lidarloc-staging.json";
inline constexpr const char* kSwapJournalSuffix = ".lidarloc-swap.json";

// What a command may replace.
struct OutputPolicy {
  std::string command;                        // recorded in the marker, e.g. "eval"
  std::vector<std::filesystem::path> inputs;  // files and folders the command reads
  bool force = false;                         // replace unmarked folders (never protected paths)
};

// Throws Error, naming the path and the reason, unless `target` may be written as a
// new output of this policy (absent, empty, written by lidarloc, or --force). First
// finishes or undoes an interrupted replacement of it (see above).
void checkOutputTarget(const std::filesystem::path& target, const OutputPolicy& policy);

// The same rules for an output that is one file (the viewer's PNGs): never an input, a
// link or a folder; an existing file only when written_by_lidarloc(file) says so, or
// with --force where the file lies inside no input. Throws Error naming the file.
void checkOutputFile(const std::filesystem::path& file, const OutputPolicy& policy,
                     const std::function<bool(const std::filesystem::path&)>& written_by_lidarloc);

// Absolute, '..' removed, linked parent folders resolved; the last name kept as it is
// (a link there is refused, not followed).
std::filesystem::path normalizedOutputPath(const std::filesystem::path& path);

// True for a staging folder, or an old output moved aside, that an interrupted command
// left: never results (readers of results folders skip them).
bool isLeftByInterruptedCommand(const std::filesystem::path& folder);

// A directory written as DIR.partial-<pid> and renamed to DIR on commit().
class AtomicDirectory {
 public:
  // Checks the target (see checkOutputTarget) and creates the staging folder.
  AtomicDirectory(std::filesystem::path target, OutputPolicy policy);
  ~AtomicDirectory();
  AtomicDirectory(const AtomicDirectory&) = delete;
  AtomicDirectory& operator=(const AtomicDirectory&) = delete;

  // Where to write now.
  const std::filesystem::path& path() const { return staging_; }
  const std::filesystem::path& target() const { return target_; }
  // Writes the marker, checks the target again and swaps the output into place.
  void commit();
  // Commits several outputs as one: either all are in place afterwards, or none
  // changed (the old outputs are back).
  static void commitAll(const std::vector<AtomicDirectory*>& outputs);

 private:
  void writeMarker() const;
  std::filesystem::path target_;
  std::filesystem::path staging_;
  OutputPolicy policy_;
  bool committed_ = false;
};

// A folder that outputs are written into without being replaced itself: RESULTS of
// `lidarloc run` (which replaces RESULTS/<method>/ only) and the demo's folder. It
// may exist (not as a file, nor as a protected path); when this creates it, it gets a
// marker, and it is removed again unless keep() is called.
class OutputContainer {
 public:
  OutputContainer(std::filesystem::path folder, const OutputPolicy& policy);
  ~OutputContainer();
  OutputContainer(const OutputContainer&) = delete;
  OutputContainer& operator=(const OutputContainer&) = delete;
  const std::filesystem::path& path() const { return folder_; }
  void keep() { keep_ = true; }

 private:
  std::filesystem::path folder_;
  bool created_ = false;
  bool keep_ = false;
};

// Writes text to path atomically (temporary file + rename), every write checked (a full
// disk is an Error naming the file). The commit flushes a whole output to disk at once.
void writeFileAtomically(const std::filesystem::path& path, const std::string& contents);

// Set by the CLI's SIGINT handler; long loops check it and throwIfInterrupted()
// throws Interrupted (error.h).
bool interruptRequested();
void requestInterrupt();
void throwIfInterrupted();

// Outputs committed by this process, so that an interrupted command can say which
// outputs it completed before it stopped.
const std::vector<std::filesystem::path>& committedOutputs();

}  // namespace lidarloc
