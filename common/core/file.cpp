#include "core/file.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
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

// Large enough that per-point writes cost a memcpy, not a system call.
constexpr size_t kWriterBuffer = size_t(1) << 18;

std::string ParentDir(const std::string& path) {
  std::string dir = std::filesystem::path(path).parent_path().string();
  return dir.empty() ? "." : dir;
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
  return FsyncDir(ParentDir(path));
}

Status WriteFileAtomic(const std::string& path, std::string_view data) {
  return WriteFileAtomic(path, std::span<const std::string_view>(&data, 1));
}

Status WriteFileAtomic(const std::string& path, std::initializer_list<std::string_view> parts) {
  return WriteFileAtomic(path, std::span<const std::string_view>(parts.begin(), parts.size()));
}

AtomicFileWriter::~AtomicFileWriter() { Discard(); }

void AtomicFileWriter::Discard() {
  if (fd_ < 0) return;
  ::close(fd_);
  fd_ = -1;
  ::unlink(tmp_.c_str());
}

Status AtomicFileWriter::Open(const std::string& path) {
  if (fd_ >= 0) return Fail(tmp_, ": already open");
  path_ = path;
  tmp_ = path + ".tmp";
  size_ = flushed_ = 0;
  buf_.clear();
  fd_ = ::open(tmp_.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) return Fail(tmp_, ": cannot create: ", Errno());
  buf_.reserve(kWriterBuffer);
  return Ok();
}

Status AtomicFileWriter::PutAt(uint64_t offset, const char* p, size_t n) {
  while (n > 0) {
    ssize_t w = ::pwrite(fd_, p, n, static_cast<off_t>(offset));
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      if (w == 0) errno = EIO;
      return Fail(tmp_, ": offset ", offset, ": write failed: ", Errno());
    }
    p += w;
    offset += static_cast<uint64_t>(w);
    n -= static_cast<size_t>(w);
  }
  return Ok();
}

Status AtomicFileWriter::Flush() {
  if (buf_.empty()) return Ok();
  Status s = PutAt(flushed_, buf_.data(), buf_.size());
  if (!s.ok()) return s;
  flushed_ += buf_.size();
  buf_.clear();
  return Ok();
}

Status AtomicFileWriter::Write(const void* data, size_t n) {
  if (fd_ < 0) return Fail(tmp_.empty() ? path_ : tmp_, ": write to a closed file");
  const char* p = static_cast<const char*>(data);
  if (buf_.size() + n > kWriterBuffer) {
    PW_TRY(Flush());
    if (n >= kWriterBuffer) {
      PW_TRY(PutAt(flushed_, p, n));
      flushed_ += n;
      size_ += n;
      return Ok();
    }
  }
  buf_.insert(buf_.end(), p, p + n);
  size_ += n;
  return Ok();
}

Status AtomicFileWriter::WriteAt(uint64_t offset, const void* data, size_t n) {
  if (fd_ < 0) return Fail(tmp_.empty() ? path_ : tmp_, ": write to a closed file");
  if (offset > size_ || n > size_ - offset)
    return Fail(tmp_, ": offset ", offset, ": rewrite of ", n, " bytes past the end (", size_, ")");
  PW_TRY(Flush());
  return PutAt(offset, static_cast<const char*>(data), n);
}

Status AtomicFileWriter::ReadAt(uint64_t offset, void* data, size_t n) {
  if (fd_ < 0) return Fail(tmp_.empty() ? path_ : tmp_, ": read from a closed file");
  if (offset > size_ || n > size_ - offset)
    return Fail(tmp_, ": offset ", offset, ": read of ", n, " bytes past the end (", size_, ")");
  PW_TRY(Flush());
  char* p = static_cast<char*>(data);
  while (n > 0) {
    ssize_t r = ::pread(fd_, p, n, static_cast<off_t>(offset));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) {
      if (r == 0) errno = EIO;
      return Fail(tmp_, ": offset ", offset, ": read back failed: ", Errno());
    }
    p += r;
    offset += static_cast<uint64_t>(r);
    n -= static_cast<size_t>(r);
  }
  return Ok();
}

Status AtomicFileWriter::Commit() {
  if (fd_ < 0) return Fail(tmp_.empty() ? path_ : tmp_, ": commit of a closed file");
  Status s = Flush();
  if (s.ok() && ::fsync(fd_) != 0) s = Fail(tmp_, ": fsync failed: ", Errno());
  if (!s.ok()) {
    Discard();
    return s;
  }
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) s = Fail(tmp_, ": close failed: ", Errno());
  if (s.ok() && ::rename(tmp_.c_str(), path_.c_str()) != 0)
    s = Fail(path_, ": cannot rename the temporary file into place: ", Errno());
  if (!s.ok()) {
    ::unlink(tmp_.c_str());
    return s;
  }
  std::vector<char>().swap(buf_);
  return FsyncDir(ParentDir(path_));
}

}  // namespace pw::core
