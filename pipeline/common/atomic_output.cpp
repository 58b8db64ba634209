#include "pipeline/common/atomic_output.h"

#include <pwd.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <system_error>

#include "lidarloc/version.h"
#include "pipeline/common/error.h"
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
  for (const fs::path& input : policy.inputs) {
    const fs::path in = resolved(input);
    if (in == target) return "it is an input of this command (" + input.string() + ")";
    if (isSameOrInside(in, target)) return "it contains " + input.string() + ", an input of this command";
  }
  return {};
}

const fs::path* enclosingInput(const fs::path& target, const OutputPolicy& policy) {
  for (const fs::path& input : policy.inputs)
    if (isSameOrInside(target, resolved(input))) return &input;
  return nullptr;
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
    if (rel == kOutputMarker) continue;
    const bool is_dir = it->is_directory() && !it->is_symlink();
    if (is_dir && fs::is_regular_file(it->path() / kOutputMarker)) it.disable_recursion_pending();
    entries.push_back(is_dir ? rel + "/" : rel);
  }
  std::sort(entries.begin(), entries.end());
  return entries;
}

void writeMarkerFile(const fs::path& dir, const std::string& command, const std::vector<std::string>& entries) {
  const nlohmann::json marker = {{"written_by", "lidarloc"},
                                 {"command", command},
                                 {"lidarloc_version", kVersion},
                                 {"time", utcTime("%Y-%m-%dT%H:%M:%SZ")},
                                 {"entries", entries}};
  writeFileAtomically(dir / kOutputMarker, dumpJson(marker));
}

void moveOrThrow(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::rename(from, to, ec);
  if (ec) throw Error("cannot move " + from.string() + " to " + to.string() + ": " + ec.message());
}

}  // namespace

bool interruptRequested() { return g_interrupted.load(std::memory_order_relaxed); }
void requestInterrupt() { g_interrupted = true; }
void throwIfInterrupted() {
  if (interruptRequested()) throw Interrupted();
}
const std::vector<fs::path>& committedOutputs() { return g_committed; }

void checkOutputTarget(const fs::path& target_path, const OutputPolicy& policy) {
  const fs::path target = resolved(target_path);
  const std::string name = target_path.string();
  if (const std::string reason = neverReplaced(target, policy); !reason.empty())
    throw Error("refusing to write output to " + name + ": " + reason);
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
  const fs::path* input = enclosingInput(target, policy);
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

AtomicDirectory::AtomicDirectory(fs::path target, OutputPolicy policy)
    : target_(withoutTrailingSlash(std::move(target))), policy_(std::move(policy)) {
  checkOutputTarget(target_, policy_);
  staging_ = withSuffix(target_, ".partial-");
  std::error_code ec;
  fs::remove_all(staging_, ec);
  if (!target_.parent_path().empty()) fs::create_directories(target_.parent_path(), ec);
  if (!fs::create_directories(staging_, ec) || ec)
    throw Error("cannot create output directory " + staging_.string() + ": " + ec.message());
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
    } catch (const fs::filesystem_error& e) {
      throw Error("cannot complete the output " + out->target_.string() + ": " + e.what());
    }
    checkOutputTarget(out->target_, out->policy_);  // again: the target may have changed meanwhile
  }
  // Old outputs aside, new ones in; any failure undoes every step taken.
  std::vector<std::pair<fs::path, fs::path>> done;  // (from, to) renames, in order
  auto undo = [&] {
    for (auto it = done.rbegin(); it != done.rend(); ++it) {
      std::error_code ec;
      fs::rename(it->second, it->first, ec);
      if (ec)
        std::fprintf(stderr, "lidarloc: warning: could not move %s back to %s: %s\n", it->second.c_str(),
                     it->first.c_str(), ec.message().c_str());
    }
  };
  std::vector<fs::path> replaced;
  try {
    for (AtomicDirectory* out : outputs) {
      std::error_code ec;
      if (!fs::exists(fs::symlink_status(out->target_, ec))) continue;
      const fs::path aside = withSuffix(out->target_, ".replaced-");
      moveOrThrow(out->target_, aside);
      done.emplace_back(out->target_, aside);
      replaced.push_back(aside);
    }
    for (AtomicDirectory* out : outputs) {
      moveOrThrow(out->staging_, out->target_);
      done.emplace_back(out->staging_, out->target_);
    }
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
}

OutputContainer::OutputContainer(fs::path folder, const OutputPolicy& policy)
    : folder_(withoutTrailingSlash(std::move(folder))) {
  if (const std::string reason = neverReplaced(resolved(folder_), policy); !reason.empty())
    throw Error("refusing to write output to " + folder_.string() + ": " + reason);
  std::error_code ec;
  const fs::file_status status = fs::status(folder_, ec);
  if (fs::exists(status)) {
    if (!fs::is_directory(status))
      throw Error("refusing to write output to " + folder_.string() + ": a file of that name exists");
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

void writeFileAtomically(const fs::path& path, const std::string& contents) {
  const fs::path tmp = withSuffix(path, ".partial-");
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw Error("cannot write " + tmp.string());
    out << contents;
    if (!out) throw Error("write failed: " + tmp.string());
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw Error("cannot move " + tmp.string() + " to " + path.string());
  }
}

}  // namespace lidarloc
