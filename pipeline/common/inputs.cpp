#include "pipeline/common/inputs.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <mutex>
#include <set>

#include "pipeline/common/error.h"

namespace lidarloc {
namespace fs = std::filesystem;
namespace {

std::mutex g_inputs_mutex;
std::set<fs::path> g_inputs;

std::string kindOf(mode_t mode) {
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

std::string sizeText(std::size_t bytes) {
  if (bytes >= (std::size_t{1} << 20)) return std::to_string(bytes >> 20) + " MiB";
  return std::to_string(bytes >> 10) + " KiB";
}

}  // namespace

void noteInput(const fs::path& path) {
  std::error_code ec;
  fs::path real = fs::weakly_canonical(fs::absolute(path, ec), ec);
  if (ec) real = fs::absolute(path).lexically_normal();
  const std::lock_guard<std::mutex> lock(g_inputs_mutex);
  g_inputs.insert(real);
}

std::vector<fs::path> notedInputs() {
  const std::lock_guard<std::mutex> lock(g_inputs_mutex);
  return {g_inputs.begin(), g_inputs.end()};
}

void requireRegularFile(const fs::path& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw InputError(path, errno == ENOENT ? "file not found" : std::string("cannot read: ") + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) throw InputError(path, "is " + kindOf(st.st_mode) + ", expected a regular file");
}

std::string readTextFile(const fs::path& path, std::size_t max_bytes, const char* what) {
  // O_NONBLOCK: opening a FIFO returns at once (then refused by its type) instead of
  // waiting for a writer.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT) throw InputError(path, "file not found");
    throw InputError(path, std::string("cannot open: ") + std::strerror(errno));
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw InputError(path, std::string("cannot read: ") + std::strerror(errno));
  if (!S_ISREG(st.st_mode))
    throw InputError(path, "is " + kindOf(st.st_mode) + ", expected a regular file (" + what + ")");
  const auto size = static_cast<std::size_t>(st.st_size);
  if (size > max_bytes)
    throw InputError(path, "is " + sizeText(size) + ", more than a " + what + " may be (" + sizeText(max_bytes) + ")");
  noteInput(path);
  std::string text(size, '\0');
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::read(fd, text.data() + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw InputError(path, std::string("read failed: ") + std::strerror(errno));
    if (n == 0) break;
    done += static_cast<std::size_t>(n);
  }
  text.resize(done);
  return text;
}

}  // namespace lidarloc
