#include "core/file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

namespace pw::core {

namespace {

std::string Errno() { return std::strerror(errno); }

// Writes n bytes at the file's position, retrying short writes and EINTR.
Status WriteAll(int fd, const char* p, size_t n, const std::string& path) {
  while (n > 0) {
    ssize_t w = ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return Fail(path, ": write failed: ", Errno());
    }
    p += w;
    n -= static_cast<size_t>(w);
  }
  return Ok();
}

Status WriteParts(const std::string& path, std::span<const std::string_view> parts) {
  int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return Fail(path, ": cannot create: ", Errno());
  for (std::string_view part : parts) {
    Status s = WriteAll(fd, part.data(), part.size(), path);
    if (!s.ok()) {
      ::close(fd);
      return s;
    }
  }
  if (::fsync(fd) != 0) {
    std::string e = Errno();
    ::close(fd);
    return Fail(path, ": fsync failed: ", e);
  }
  if (::close(fd) != 0) return Fail(path, ": close failed: ", Errno());
  return Ok();
}

}  // namespace

Result<std::string> ReadWholeFile(const std::string& path) {
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return Fail(path, ": cannot open: ", Errno());
  std::string s;
  char buf[1 << 16];
  for (;;) {
    ssize_t r = ::read(fd, buf, sizeof buf);
    if (r < 0) {
      if (errno == EINTR) continue;
      std::string e = Errno();
      ::close(fd);
      return Fail(path, ": read failed: ", e);
    }
    if (r == 0) break;
    s.append(buf, static_cast<size_t>(r));
  }
  ::close(fd);
  return s;
}

Status WriteFileDurable(const std::string& path, const void* data, size_t n) {
  const std::string_view part(static_cast<const char*>(data), n);
  return WriteParts(path, std::span<const std::string_view>(&part, 1));
}

Status FsyncDir(const std::string& dir) {
  int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return Fail(dir, ": cannot open directory: ", Errno());
  int r = ::fsync(fd);
  ::close(fd);
  if (r != 0) return Fail(dir, ": fsync of the directory failed: ", Errno());
  return Ok();
}

Status WriteFileAtomic(const std::string& path, std::span<const std::string_view> parts) {
  const std::string tmp = path + ".tmp";
  Status s = WriteParts(tmp, parts);
  if (s.ok() && ::rename(tmp.c_str(), path.c_str()) != 0)
    s = Fail(path, ": cannot rename the temporary file into place: ", Errno());
  if (!s.ok()) {
    ::unlink(tmp.c_str());
    return s;
  }
  std::string dir = std::filesystem::path(path).parent_path().string();
  return FsyncDir(dir.empty() ? "." : dir);
}

Status WriteFileAtomic(const std::string& path, std::string_view data) {
  return WriteFileAtomic(path, std::span<const std::string_view>(&data, 1));
}

Status WriteFileAtomic(const std::string& path, std::initializer_list<std::string_view> parts) {
  return WriteFileAtomic(path, std::span<const std::string_view>(parts.begin(), parts.size()));
}

}  // namespace pw::core
