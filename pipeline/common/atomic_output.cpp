#include "pipeline/common/atomic_output.h"

#include <fcntl.h>
#include <pwd.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <system_error>

#include "lidarloc/version.h"
#include "pipeline/common/error.h"
#include "pipeline/common/inputs.h"
#include "pipeline/common/json_io.h"
#include "pipeline/common/utc_time.h"

namespace lidarloc {
namespace fs = std::filesystem;
namespace {
std::atomic<bool> g_interrupted{false};
std::vector<fs::path> g_committed;

fs::path withSuffix(const fs::path& target, const std::string& suffix) {
  return target.string() + suffix + std::to_string(::getpid());
}

fs::path withoutTrailingSlash(fs::path p) {
  if (!p.has_filename() && p.has_parent_path()) p = p.parent_path();
  return p;
}

// Absolute, with symbolic links and '..' resolved as far as the path exists.
fs::path resolved(const fs::path& p) {
  std::error_code ec;
  fs::path r = fs::weakly_canonical(fs::absolute(p), ec);
  if (ec) r = fs::absolute(p).lexically_normal();
  return withoutTrailingSlash(r);
}

// True when `inner` is `outer` or lies inside it (both resolved).
bool isSameOrInside(const fs::path& inner, const fs::path& outer) {
  auto i = inner.begin();
  for (auto o = outer.begin(); o != outer.end(); ++o, ++i)
    if (i == inner.end() || *i != *o) return false;
  return true;
}

struct FileIdentity {
  dev_t device = 0;
  ino_t inode = 0;
  bool operator==(const FileIdentity& o) const { return device == o.device && inode == o.inode; }
  bool operator<(const FileIdentity& o) const { return device != o.device ? device < o.device : inode < o.inode; }
};
std::optional<FileIdentity> identityOf(const fs::path& p) {
  struct stat st {};
  if (::stat(p.c_str(), &st) != 0) return std::nullopt;
  return FileIdentity{st.st_dev, st.st_ino};
}

// Every input of the command: the policy's and every file or folder read so far, by
// real path.
std::vector<std::pair<fs::path, fs::path>> allInputs(const OutputPolicy& policy) {
  std::vector<std::pair<fs::path, fs::path>> inputs;  // (as named, real path)
  for (const fs::path& input : policy.inputs) inputs.emplace_back(input, resolved(input));
  for (const fs::path& read : notedInputs()) inputs.emplace_back(read, read);
  return inputs;
}

std::vector<fs::path> homeFolders() {
  std::vector<fs::path> homes;
  if (const char* home = std::getenv("HOME"); home && *home) homes.push_back(resolved(home));
  if (const passwd* pw = ::getpwuid(::getuid()); pw && pw->pw_dir && *pw->pw_dir) homes.push_back(resolved(pw->pw_dir));
  return homes;
}

// Why `target` may never be replaced, --force or not; empty when it may.
std::string neverReplaced(const fs::path& target, const OutputPolicy& policy) {
  if (target == target.root_path()) return "it is the root folder";
  for (const fs::path& home : homeFolders())
    if (target == home) return "it is your home folder";
  std::error_code ec;
  const fs::path cwd = resolved(fs::current_path(ec));
  if (!ec && isSameOrInside(cwd, target))
    return target == cwd ? "it is the working folder" : "it contains the working folder";
  const auto inputs = allInputs(policy);
  for (const auto& [input, in] : inputs) {
    if (in == target) return "it is an input of this command (" + input.string() + ")";
    if (isSameOrInside(in, target)) return "it contains " + input.string() + ", an input of this command";
  }
  // The same folder under another name (a bind mount, a hard-linked file): by device
  // and inode, the target against every input and every folder that holds one.
  const std::optional<FileIdentity> target_id = identityOf(target);
  if (!target_id) return {};
  std::map<fs::path, std::optional<FileIdentity>> seen;
  for (const auto& [input, in] : inputs) {
    for (fs::path p = in; !p.empty(); p = p.parent_path()) {
      auto [it, fresh] = seen.emplace(p, std::nullopt);
      if (fresh) it->second = identityOf(p);
      if (it->second && *it->second == *target_id)
        return p == in ? "it is " + input.string() + ", an input of this command, under another name"
                       : "it contains " + input.string() + ", an input of this command (as " + p.string() + ")";
      if (!fresh || p == p.root_path()) break;
    }
  }
  return {};
}

std::optional<fs::path> enclosingInput(const fs::path& target, const OutputPolicy& policy) {
  for (const auto& [input, in] : allInputs(policy))
    if (isSameOrInside(target, in)) return input;
  return std::nullopt;
}

// The entries a marker lists (relative, '/'-separated; folders end in '/'); nullopt
// without a readable marker.
std::optional<std::set<std::string>> markerEntries(const fs::path& dir) {
  const fs::path marker = dir / kOutputMarker;
  std::error_code ec;
  if (!fs::is_regular_file(marker, ec)) return std::nullopt;
  std::ifstream in(marker, std::ios::binary);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("entries") || !j["entries"].is_array()) return std::nullopt;
  std::set<std::string> entries;
  for (const auto& e : j["entries"])
    if (e.is_string()) entries.insert(e.get<std::string>());
  return entries;
}

// Entries of `dir` that lidarloc did not write: not listed by its marker, and not
// inside a folder whose own marker lists them. Relative to `dir`, at most `limit`.
void collectForeign(const fs::path& dir, const std::string& prefix, std::vector<std::string>& foreign,
                    std::size_t limit) {
  const auto listed = markerEntries(dir);
  std::error_code ec;
  fs::recursive_directory_iterator it(dir, ec), end;
  if (ec) {
    foreign.push_back(prefix + " (unreadable: " + ec.message() + ")");
    return;
  }
  for (; it != end && foreign.size() < limit; it.increment(ec)) {
    if (ec) {
      foreign.push_back(prefix + " (unreadable: " + ec.message() + ")");
      return;
    }
    const std::string rel = it->path().lexically_relative(dir).generic_string();
    if (rel == kOutputMarker && it.depth() == 0) continue;
    const bool is_dir = it->is_directory(ec) && !it->is_symlink(ec);
    if (is_dir && fs::is_regular_file(it->path() / kOutputMarker, ec)) {
      collectForeign(it->path(), prefix + rel + "/", foreign, limit);
      it.disable_recursion_pending();
      continue;
    }
    const std::string entry = is_dir ? rel + "/" : rel;
    if (!listed || !listed->count(entry)) foreign.push_back(prefix + entry);
  }
}

std::vector<std::string> manifest(const fs::path& dir) {
  std::vector<std::string> entries;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator(); ++it) {
    const std::string rel = it->path().lexically_relative(dir).generic_string();
    if (rel == kOutputMarker || rel == kStagingMarker) continue;
    const bool is_dir = it->is_directory() && !it->is_symlink();
    if (is_dir && fs::is_regular_file(it->path() / kOutputMarker)) it.disable_recursion_pending();
    entries.push_back(is_dir ? rel + "/" : rel);
  }
  std::sort(entries.begin(), entries.end());
  return entries;
}

// ---------------------------------------------------------------- checked, durable writes
[[noreturn]] void throwWriteError(const fs::path& path, const char* what, int error) {
  throw Error(std::string(what) + " " + path.string() + ": " + std::strerror(error));
}

// Writes a new file with every byte checked; with `durable`, flushed to the disk
// (fsync) before it is closed.
void writeChecked(const fs::path& path, const std::string& contents, bool durable) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throwWriteError(path, "cannot write", errno);
  std::size_t done = 0;
  while (done < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int error = n < 0 ? errno : ENOSPC;
      ::close(fd);
      ::unlink(path.c_str());
      throwWriteError(path, "write failed:", error);
    }
    done += static_cast<std::size_t>(n);
  }
  if (durable && ::fsync(fd) != 0) {
    const int error = errno;
    ::close(fd);
    ::unlink(path.c_str());
    throwWriteError(path, "cannot flush to disk", error);
  }
  if (::close(fd) != 0) {
    const int error = errno;
    ::unlink(path.c_str());
    throwWriteError(path, "write failed:", error);
  }
}

void renameChecked(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::rename(from, to, ec);
  if (ec) throw Error("cannot move " + from.string() + " to " + to.string() + ": " + ec.message());
}

// Makes a folder's entries (renames, new files) durable. Errors other than a file
// system that cannot sync folders are reported.
void syncFolder(const fs::path& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  const int rc = ::fsync(fd);
  const int error = errno;
  ::close(fd);
  if (rc != 0 && error != EINVAL && error != EROFS) throwWriteError(dir, "cannot flush to disk", error);
}

// Flushes everything written on the file system that holds dir (one syncfs for all the
// files a command wrote into its staging folder).
void syncFileSystemOf(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throwWriteError(dir, "cannot open", errno);
  const int rc = ::syncfs(fd);
  const int error = errno;
  ::close(fd);
  if (rc != 0) throwWriteError(dir, "cannot flush to disk", error);
}

// A temporary file beside path, renamed onto it; with `durable`, the file and then its
// folder's entry flushed to disk.
void replaceFile(const fs::path& path, const std::string& contents, bool durable) {
  const fs::path tmp = withSuffix(path, ".partial-");
  writeChecked(tmp, contents, durable);
  try {
    renameChecked(tmp, path);
  } catch (const Error&) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
  if (durable) syncFolder(path.parent_path());
}

void writeFileDurably(const fs::path& path, const std::string& contents) { replaceFile(path, contents, true); }

void writeMarkerFile(const fs::path& dir, const std::string& command, const std::vector<std::string>& entries) {
  const nlohmann::json marker = {{"written_by", "lidarloc"},
                                 {"command", command},
                                 {"lidarloc_version", kVersion},
                                 {"time", utcTime("%Y-%m-%dT%H:%M:%SZ")},
                                 {"entries", entries}};
  writeFileDurably(dir / kOutputMarker, dumpJson(marker));
}

// ---------------------------------------------------------------- processes
// The start time of a process (field 22 of /proc/PID/stat), which tells a live
// process from a later one that reuses its pid.
std::optional<unsigned long long> processStart(long pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat;
  if (!std::getline(in, stat)) return std::nullopt;
  const std::size_t comm_end = stat.rfind(')');
  if (comm_end == std::string::npos) return std::nullopt;
  std::istringstream fields(stat.substr(comm_end + 2));
  std::string field;
  for (int k = 3; k <= 22 && fields >> field; ++k)
    if (k == 22) return std::stoull(field);
  return std::nullopt;
}

nlohmann::json thisProcess() {
  const long pid = ::getpid();
  return {{"pid", pid}, {"start", processStart(pid).value_or(0)}};
}

bool isRunning(const nlohmann::json& process) {
  if (!process.is_object() || !process.contains("pid") || !process["pid"].is_number_integer()) return false;
  const long pid = process["pid"].get<long>();
  const auto start = processStart(pid);
  return start && process.contains("start") && process["start"].is_number() &&
         *start == process["start"].get<unsigned long long>();
}

// A running process of a lidarloc executable (for files that name only a pid).
bool isLidarlocProcess(long pid) {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/" + std::to_string(pid) + "/exe", ec);
  return !ec && exe.filename().string().rfind("lidarloc", 0) == 0;
}

std::optional<nlohmann::json> lidarlocJson(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(fs::symlink_status(file, ec)) || fs::file_size(file, ec) > (1u << 20)) return std::nullopt;
  std::ifstream in(file, std::ios::binary);
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object() || j.value("written_by", "") != "lidarloc") return std::nullopt;
  return j;
}

// ---------------------------------------------------------------- staging and recovery
// A staging folder is OUT.partial-<pid>[-<k>] and holds kStagingMarker while a command
// writes it. Before the first rename of a commit, every target gets a journal
// (OUT.lidarloc-swap.json) that lists the whole commit: target, staging folder, the
// name the old output is moved aside to, and whether there was one.
fs::path journalOf(const fs::path& target) { return target.string() + kSwapJournalSuffix; }

std::optional<nlohmann::json> stagingMarkerOf(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(fs::symlink_status(dir, ec))) return std::nullopt;
  return lidarlocJson(dir / kStagingMarker);
}

void say(const std::string& message) { std::fprintf(stderr, "lidarloc: %s\n", message.c_str()); }

// Finishes or undoes the commit a journal describes: the new outputs stay when every
// one of them was moved in, else every old output is put back. Says which.
void recoverFromJournal(const nlohmann::json& journal) {
  struct Entry {
    fs::path target, staging, aside;
    bool had_old = false;
  };
  std::vector<Entry> entries;
  for (const auto& e : journal["outputs"])
    entries.push_back({e.at("target").get<std::string>(), e.at("staging").get<std::string>(),
                       e.at("aside").get<std::string>(), e.at("had_old").get<bool>()});
  std::error_code ec;
  const bool all_moved_in = std::all_of(entries.begin(), entries.end(), [&](const Entry& e) {
    return !fs::exists(fs::symlink_status(e.staging, ec)) && fs::exists(fs::symlink_status(e.target, ec));
  });
  std::string targets;
  for (const Entry& e : entries) targets += (targets.empty() ? "" : ", ") + e.target.string();
  if (all_moved_in) {
    for (const Entry& e : entries) fs::remove_all(e.aside, ec);
    say("an interrupted lidarloc command (pid " + std::to_string(journal.value("pid", 0L)) +
        ") had moved its new output into place: finished its replacement of " + targets +
        " (the old output is removed)");
  } else {
    for (const Entry& e : entries) {
      const bool staging_left = fs::exists(fs::symlink_status(e.staging, ec));
      const bool target_there = fs::exists(fs::symlink_status(e.target, ec));
      const bool aside_there = fs::exists(fs::symlink_status(e.aside, ec));
      // A target whose staging folder is gone is the new output: back where it was staged.
      if (!staging_left && target_there && (aside_there || !e.had_old)) renameChecked(e.target, e.staging);
      if (aside_there) renameChecked(e.aside, e.target);
      fs::remove_all(e.staging, ec);
    }
    say("an interrupted lidarloc command (pid " + std::to_string(journal.value("pid", 0L)) +
        ") had not finished replacing " + targets + ": the old output is restored and the unfinished one removed");
  }
  for (const Entry& e : entries) fs::remove(journalOf(e.target), ec);
  for (const Entry& e : entries) syncFolder(e.target.parent_path());
}

const std::regex& leftoverPattern() {
  static const std::regex pattern(R"((.+)\.(partial|replaced)-(\d+)(-\d+)?)");
  return pattern;
}

// Before a command writes `target`: an interrupted commit of it is finished or undone,
// and staging folders of it that no running process owns are removed.
void recoverInterrupted(const fs::path& target) {
  if (const auto journal = lidarlocJson(journalOf(target))) {
    if (isRunning(journal->value("process", nlohmann::json()))) {
      throw Error("refusing to write output to " + target.string() + ": another lidarloc command (pid " +
                  std::to_string(journal->value("pid", 0L)) + ") is replacing it now");
    }
    try {
      recoverFromJournal(*journal);
    } catch (const std::exception& e) {
      throw Error("cannot recover " + target.string() + " from an interrupted lidarloc command (" + e.what() +
                  "); see " + journalOf(target).string() + " and the README's 'Recovering an interrupted command'");
    }
  }
  std::error_code ec;
  const fs::path parent = target.parent_path();
  if (!fs::is_directory(parent, ec)) return;
  const std::string name = target.filename().string();
  std::vector<fs::path> stale;
  for (const auto& entry : fs::directory_iterator(parent, ec)) {
    std::smatch m;
    const std::string entry_name = entry.path().filename().string();
    if (!std::regex_match(entry_name, m, leftoverPattern()) || m[1] != name || m[2] != "partial") continue;
    const auto marker = stagingMarkerOf(entry.path());
    if (marker && !isRunning(marker->value("process", nlohmann::json()))) stale.push_back(entry.path());
  }
  for (const fs::path& dir : stale) {
    fs::remove_all(dir, ec);
    say("removed " + dir.string() + ", the unfinished output of an interrupted lidarloc command");
  }
  // A journal killed while it was written (before any output was moved).
  const std::string unfinished_journal = name + kSwapJournalSuffix + ".partial-";
  for (const auto& entry : fs::directory_iterator(parent, ec)) {
    const std::string entry_name = entry.path().filename().string();
    if (entry_name.rfind(unfinished_journal, 0) != 0) continue;
    const std::string pid = entry_name.substr(unfinished_journal.size());
    if (!pid.empty() && pid.size() < 10 && std::all_of(pid.begin(), pid.end(), ::isdigit) &&
        !isLidarlocProcess(std::stol(pid)))
      fs::remove(entry.path(), ec);
  }
}

}  // namespace

bool interruptRequested() { return g_interrupted.load(std::memory_order_relaxed); }
void requestInterrupt() { g_interrupted = true; }
void throwIfInterrupted() {
  if (interruptRequested()) throw Interrupted();
}
const std::vector<fs::path>& committedOutputs() { return g_committed; }

fs::path normalizedOutputPath(const fs::path& path) {
  const fs::path lexical = withoutTrailingSlash(fs::absolute(path).lexically_normal());
  if (!lexical.has_filename()) return lexical;
  std::error_code ec;
  const fs::path parent = fs::weakly_canonical(lexical.parent_path(), ec);
  return ec ? lexical : parent / lexical.filename();
}

bool isLeftByInterruptedCommand(const fs::path& folder) {
  if (const auto marker = stagingMarkerOf(folder)) return true;
  std::smatch m;
  const std::string name = folder.filename().string();
  if (!std::regex_match(name, m, leftoverPattern())) return false;
  return lidarlocJson(journalOf(folder.parent_path() / m[1].str())).has_value();
}

void checkOutputTarget(const fs::path& target_path, const OutputPolicy& policy) {
  const fs::path target = resolved(target_path);
  const std::string name = target_path.string();
  if (const std::string reason = neverReplaced(target, policy); !reason.empty())
    throw Error("refusing to write output to " + name + ": " + reason);
  recoverInterrupted(normalizedOutputPath(target_path));
  std::error_code ec;
  const fs::file_status status = fs::symlink_status(target_path, ec);
  if (!fs::exists(status)) return;
  if (fs::is_symlink(status))
    throw Error("refusing to write output to " + name + ": it is a symbolic link (choose the folder itself)");
  if (!fs::is_directory(status))
    throw Error("refusing to write output to " + name +
                ": a file of that name exists (lidarloc writes a folder there and never replaces files)");
  constexpr std::size_t kListed = 4;
  std::vector<std::string> foreign;
  collectForeign(target_path, "", foreign, kListed + 1);
  if (foreign.empty()) return;
  const std::optional<fs::path> input = enclosingInput(target, policy);
  if (policy.force && !input) return;
  std::string listing;
  for (std::size_t i = 0; i < std::min(kListed, foreign.size()); ++i) listing += (i ? ", " : "") + foreign[i];
  if (foreign.size() > kListed) listing += ", ...";
  const bool marked = markerEntries(target_path).has_value();
  std::string message = "refusing to replace " + name + ": " +
                        (marked ? "it holds entries lidarloc did not write (" + listing + ")"
                                : "it is not empty and was not written by lidarloc (no " + std::string(kOutputMarker) +
                                      "; it holds " + listing + ")");
  message += input ? "; it lies inside " + input->string() + ", an input of this command, so --force does not apply"
                   : ". Choose another --out, move those entries away, or add --force to replace the folder anyway";
  throw Error(message);
}

void checkOutputFile(const fs::path& file, const OutputPolicy& policy,
                     const std::function<bool(const fs::path&)>& written_by_lidarloc) {
  const fs::path target = normalizedOutputPath(file);
  const std::string name = file.string();
  if (const std::string reason = neverReplaced(resolved(target), policy); !reason.empty())
    throw Error("refusing to write " + name + ": " + reason);
  std::error_code ec;
  const fs::file_status status = fs::symlink_status(target, ec);
  if (!fs::exists(status)) return;
  if (fs::is_symlink(status)) throw Error("refusing to write " + name + ": it is a symbolic link");
  if (!fs::is_regular_file(status)) throw Error("refusing to write " + name + ": it exists and is not a file");
  if (written_by_lidarloc(target)) return;
  if (const std::optional<fs::path> input = enclosingInput(resolved(target), policy))
    throw Error("refusing to replace " + name + ": lidarloc did not write it, and it lies inside " + input->string() +
                ", an input of this command, so --force does not apply");
  if (!policy.force)
    throw Error("refusing to replace " + name +
                ": lidarloc did not write it. Choose another file name, or add --force to replace it anyway");
}

AtomicDirectory::AtomicDirectory(fs::path target, OutputPolicy policy)
    : target_(normalizedOutputPath(target)), policy_(std::move(policy)) {
  checkOutputTarget(target_, policy_);
  std::error_code ec;
  if (!target_.parent_path().empty()) fs::create_directories(target_.parent_path(), ec);
  // A fresh staging folder: whatever already has the name is left alone.
  const fs::path first = withSuffix(target_, ".partial-");
  staging_ = first;
  for (int k = 2; !fs::create_directory(staging_, ec); ++k) {
    if (ec || k > 100) throw Error("cannot create output directory " + staging_.string() + ": " + ec.message());
    staging_ = first.string() + "-" + std::to_string(k);
  }
  const nlohmann::json marker = {{"written_by", "lidarloc"},
                                 {"command", policy_.command},
                                 {"staging_for", target_.string()},
                                 {"process", thisProcess()}};
  writeChecked(staging_ / kStagingMarker, dumpJson(marker), false);
}

AtomicDirectory::~AtomicDirectory() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

void AtomicDirectory::writeMarker() const { writeMarkerFile(staging_, policy_.command, manifest(staging_)); }

void AtomicDirectory::commit() { commitAll({this}); }

void AtomicDirectory::commitAll(const std::vector<AtomicDirectory*>& outputs) {
  for (AtomicDirectory* out : outputs) {
    try {
      out->writeMarker();
      syncFileSystemOf(out->staging_);
    } catch (const std::exception& e) {
      throw Error("cannot complete the output " + out->target_.string() + ": " + e.what());
    }
    checkOutputTarget(out->target_, out->policy_);  // again: the target may have changed meanwhile
  }
  nlohmann::json journal = {{"written_by", "lidarloc"},
                            {"what",
                             "a replacement of lidarloc outputs in progress; see the README, 'Recovering "
                             "an interrupted command'"},
                            {"process", thisProcess()},
                            {"pid", static_cast<long>(::getpid())},
                            {"outputs", nlohmann::json::array()}};
  std::vector<fs::path> asides;
  for (AtomicDirectory* out : outputs) {
    std::error_code ec;
    const bool had_old = fs::exists(fs::symlink_status(out->target_, ec));
    asides.push_back(withSuffix(out->target_, ".replaced-"));
    journal["outputs"].push_back({{"target", out->target_.string()},
                                  {"staging", out->staging_.string()},
                                  {"aside", asides.back().string()},
                                  {"had_old", had_old}});
  }
  // Old outputs aside, new ones in; any failure undoes every step taken.
  std::vector<std::pair<fs::path, fs::path>> done;  // (from, to) renames, in order
  std::vector<fs::path> journals;
  auto undo = [&] {
    for (auto it = done.rbegin(); it != done.rend(); ++it) {
      std::error_code ec;
      fs::rename(it->second, it->first, ec);
      if (ec)
        std::fprintf(stderr, "lidarloc: warning: could not move %s back to %s: %s\n", it->second.c_str(),
                     it->first.c_str(), ec.message().c_str());
    }
    for (const fs::path& j : journals) {
      std::error_code ec;
      fs::remove(j, ec);
    }
  };
  std::vector<fs::path> replaced;
  try {
    const std::string journal_text = dumpJson(journal);
    for (AtomicDirectory* out : outputs) {
      writeFileDurably(journalOf(out->target_), journal_text);
      journals.push_back(journalOf(out->target_));
    }
    for (AtomicDirectory* out : outputs) {
      std::error_code ec;
      fs::remove(out->staging_ / kStagingMarker, ec);
    }
    for (std::size_t i = 0; i < outputs.size(); ++i) {
      AtomicDirectory* out = outputs[i];
      std::error_code ec;
      if (!fs::exists(fs::symlink_status(out->target_, ec))) continue;
      renameChecked(out->target_, asides[i]);
      done.emplace_back(out->target_, asides[i]);
      replaced.push_back(asides[i]);
    }
    for (AtomicDirectory* out : outputs) {
      renameChecked(out->staging_, out->target_);
      done.emplace_back(out->staging_, out->target_);
    }
    for (AtomicDirectory* out : outputs) syncFolder(out->target_.parent_path());
  } catch (const Error&) {
    undo();
    throw;
  }
  for (AtomicDirectory* out : outputs) {
    out->committed_ = true;
    g_committed.push_back(out->target_);
  }
  for (const fs::path& aside : replaced) {
    std::error_code ec;
    fs::remove_all(aside, ec);
    if (ec)
      std::fprintf(stderr,
                   "lidarloc: warning: the new output is in place, but the old one could not be removed "
                   "completely: %s is left (%s)\n",
                   aside.c_str(), ec.message().c_str());
  }
  for (const fs::path& j : journals) {
    std::error_code ec;
    fs::remove(j, ec);
  }
}

OutputContainer::OutputContainer(fs::path folder, const OutputPolicy& policy) : folder_(normalizedOutputPath(folder)) {
  if (const std::string reason = neverReplaced(resolved(folder_), policy); !reason.empty())
    throw Error("refusing to write output to " + folder.string() + ": " + reason);
  std::error_code ec;
  const fs::file_status status = fs::status(folder_, ec);
  if (fs::exists(status)) {
    if (!fs::is_directory(status))
      throw Error("refusing to write output to " + folder.string() + ": a file of that name exists");
    return;
  }
  fs::create_directories(folder_, ec);
  if (ec) throw Error("cannot create output folder " + folder_.string() + ": " + ec.message());
  created_ = true;
  writeMarkerFile(folder_, policy.command, {});
}

OutputContainer::~OutputContainer() {
  if (!created_ || keep_) return;
  // Removed only when nothing but the marker is there (an output committed inside
  // it keeps it, marker and all).
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder_, ec))
    if (entry.path().filename() != kOutputMarker) return;
  fs::remove(folder_ / kOutputMarker, ec);
  fs::remove(folder_, ec);
}

void writeFileAtomically(const fs::path& path, const std::string& contents) { replaceFile(path, contents, false); }

}  // namespace lidarloc
