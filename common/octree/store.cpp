#include "octree/store.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "core/crc32c.h"
#include "octree/format.h"

namespace pw::octree {

namespace fs = std::filesystem;
using core::Fail;

namespace {
std::string Errno() { return std::strerror(errno); }
}  // namespace

core::Result<std::vector<uint8_t>> ReadNodeBytes(int fd, const Node& n, const std::string& where,
                                                 bool check, uint64_t max_bytes) {
  uint64_t want = std::min<uint64_t>(n.bytes, max_bytes);
  std::vector<uint8_t> buf(want);
  uint64_t done = 0;
  while (done < want) {
    ssize_t r = ::pread(fd, buf.data() + done, want - done, static_cast<off_t>(n.offset + done));
    if (r < 0) {
      if (errno == EINTR) continue;
      return Fail(where, ": node ", ToString(n.key), ": read at offset ",
                  std::to_string(n.offset + done), " failed: ", Errno());
    }
    if (r == 0)
      return Fail(where, ": node ", ToString(n.key), ": file ends at offset ",
                  std::to_string(n.offset + done), ", before the node's ", std::to_string(n.bytes),
                  " bytes at offset ", std::to_string(n.offset));
    done += static_cast<uint64_t>(r);
  }
  if (check && want == n.bytes) {
    uint32_t crc = core::Crc32c(buf.data(), buf.size());
    if (crc != n.checksum) {
      char b[64];
      std::snprintf(b, sizeof b, " (stored %08x, data %08x)", n.checksum, crc);
      return Fail(where, ": node ", ToString(n.key), ": checksum mismatch", b);
    }
  }
  return buf;
}

core::Result<std::vector<uint8_t>> ReadNodeBlocks(int fd, const Node& n, const std::string& where,
                                                  uint32_t block_records, size_t record_bytes,
                                                  uint64_t first, uint64_t count) {
  const uint64_t end = first + count;
  if (block_records == 0 || first % block_records != 0 ||
      (end % block_records != 0 && end != n.point_count) || end > n.point_count ||
      n.block_crc.size() != BlockCount(n.point_count, block_records))
    return Fail(where, ": node ", ToString(n.key), ": records [", std::to_string(first), ", ",
                std::to_string(end), ") are not whole blocks of the node");
  std::vector<uint8_t> buf(size_t(count * record_bytes));
  const uint64_t start = n.offset + first * record_bytes;
  uint64_t done = 0;
  while (done < buf.size()) {
    ssize_t r = ::pread(fd, buf.data() + done, buf.size() - done, static_cast<off_t>(start + done));
    if (r < 0) {
      if (errno == EINTR) continue;
      return Fail(where, ": node ", ToString(n.key), ": read at offset ",
                  std::to_string(start + done), " failed: ", Errno());
    }
    if (r == 0)
      return Fail(where, ": node ", ToString(n.key), ": file ends at offset ",
                  std::to_string(start + done), ", before the node's ", std::to_string(n.bytes),
                  " bytes at offset ", std::to_string(n.offset));
    done += static_cast<uint64_t>(r);
  }
  const uint64_t block_bytes = uint64_t(block_records) * record_bytes;
  for (uint64_t b = first / block_records, at = 0; at < buf.size(); ++b, at += block_bytes) {
    const size_t len = size_t(std::min<uint64_t>(block_bytes, buf.size() - at));
    const uint32_t crc = core::Crc32c(buf.data() + at, len);
    if (crc != n.block_crc[size_t(b)]) {
      char s[64];
      std::snprintf(s, sizeof s, " (stored %08x, data %08x)", n.block_crc[size_t(b)], crc);
      const uint64_t r0 = b * block_records;
      return Fail(where, ": node ", ToString(n.key), ": block ", std::to_string(b), " (records ",
                  std::to_string(r0), "..", std::to_string(r0 + len / record_bytes - 1),
                  "): checksum mismatch", s);
    }
  }
  return buf;
}

core::Result<ModelLock> ModelLock::Acquire(const std::string& dir) {
  std::string path = dir + "/" + kLockFile;
  int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return Fail(path, ": cannot open the lock file: ", Errno());
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    return Fail(dir, ": another process is updating this model (", kLockFile, " is locked)");
  }
  return ModelLock(fd);
}

ModelLock::~ModelLock() {
  if (fd_ >= 0) ::close(fd_);
}

core::Result<PackWriter> PackWriter::Open(const std::string& dir, uint32_t index,
                                          uint64_t committed) {
  std::string path = dir + "/" + PackName(index);
  int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return Fail(path, ": cannot open: ", Errno());
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    ::close(fd);
    return Fail(path, ": stat failed: ", Errno());
  }
  if (static_cast<uint64_t>(st.st_size) < committed) {
    ::close(fd);
    return Fail(path, ": holds ", std::to_string(st.st_size), " bytes, fewer than the ",
                std::to_string(committed), " committed");
  }
  if (static_cast<uint64_t>(st.st_size) > committed &&
      ::ftruncate(fd, static_cast<off_t>(committed)) != 0) {
    ::close(fd);
    return Fail(path, ": cannot truncate to its committed length: ", Errno());
  }
  return PackWriter(fd, index, committed, path);
}

PackWriter::PackWriter(PackWriter&& o) noexcept
    : fd_(o.fd_), index_(o.index_), end_(o.end_.load()), path_(std::move(o.path_)) {
  o.fd_ = -1;
}

PackWriter::~PackWriter() {
  if (fd_ >= 0) ::close(fd_);
}

core::Result<uint64_t> PackWriter::Append(const void* data, size_t n) {
  uint64_t off = Reserve(n);
  PW_TRY(WriteAt(off, data, n));
  return off;
}

core::Status PackWriter::WriteAt(uint64_t off, const void* data, size_t n) {
  auto p = static_cast<const char*>(data);
  size_t done = 0;
  while (done < n) {
    ssize_t w = ::pwrite(fd_, p + done, n - done, static_cast<off_t>(off + done));
    if (w < 0) {
      if (errno == EINTR) continue;
      return Fail(path_, ": write at offset ", std::to_string(off + done), " failed: ", Errno());
    }
    done += static_cast<size_t>(w);
  }
  return core::Ok();
}

core::Status PackWriter::Sync() {
  if (::fsync(fd_) != 0) return Fail(path_, ": fsync failed: ", Errno());
  return core::Ok();
}

void CommitFaultPoint(const char* step) {
  static const char* const wanted = std::getenv("PW_FAULT_COMMIT_STEP");
  static const char* const action = std::getenv("PW_FAULT_COMMIT_ACTION");
  if (!wanted || std::strcmp(wanted, step) != 0) return;
  ::raise(action && std::strcmp(action, "stop") == 0 ? SIGSTOP : SIGKILL);
}

core::Status CommitGeneration(const std::string& dir, Metadata& m, const std::vector<Node>& nodes) {
  m.version = kFormatVersion;  // EncodeHierarchy writes this version
  m.block_records = kBlockRecords;
  for (const Node& n : nodes)
    if (n.block_crc.size() != BlockCount(n.point_count, kBlockRecords))
      return Fail(dir, ": node ", ToString(n.key), " has ", std::to_string(n.block_crc.size()),
                  " block checksums for ", std::to_string(n.point_count),
                  " points (a writer did not compute them)");
  std::vector<uint8_t> h = EncodeHierarchy(nodes, m.generation);
  m.hierarchy_file = HierarchyName(m.generation);
  m.hierarchy_bytes = h.size();
  m.hierarchy_crc = core::Crc32c(h.data(), h.size());
  m.node_count = nodes.size();
  PW_TRY(WriteFileDurable(dir + "/" + m.hierarchy_file, h.data(), h.size()));
  CommitFaultPoint("hierarchy");
  std::string text = EncodeMetadata(m);
  std::string tmp = dir + "/" + kMetadataTemp;
  PW_TRY(WriteFileDurable(tmp, text.data(), text.size()));
  CommitFaultPoint("before-rename");
  if (::rename(tmp.c_str(), (dir + "/" + kMetadataFile).c_str()) != 0)
    return Fail(tmp, ": rename to ", kMetadataFile, " failed: ", Errno());
  CommitFaultPoint("after-rename");
  // The new entry survives a power cut only once the directory is fsynced.
  int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd < 0) return Fail(dir, ": cannot open the directory to fsync it: ", Errno());
  CommitFaultPoint("before-dir-fsync");
  const int synced = ::fsync(dir_fd);
  const std::string error = synced != 0 ? Errno() : std::string();
  ::close(dir_fd);
  if (synced != 0) return Fail(dir, ": fsync of the directory failed: ", error);
  return core::Ok();
}

namespace {
// Parses "prefix<number>suffix"; returns false when the name has another shape.
bool NumberedName(const std::string& name, const std::string& prefix, const std::string& suffix,
                  uint64_t& n) {
  if (name.size() <= prefix.size() + suffix.size() || name.compare(0, prefix.size(), prefix) != 0 ||
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
    return false;
  std::string mid = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
  if (mid.empty() || mid.size() > 18 || mid.find_first_not_of("0123456789") != std::string::npos)
    return false;
  n = std::stoull(mid);
  return true;
}

template <class Fn>
void ForLeftovers(const std::string& dir, const Metadata& m, Fn fn) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    std::string name = e.path().filename().string();
    uint64_t n = 0;
    if (name == kMetadataTemp) {
      fn(e.path(), "an uncommitted metadata file", uint64_t{0}, false);
    } else if (NumberedName(name, "hierarchy-", ".bin", n)) {
      if (name != m.hierarchy_file)
        fn(e.path(), "a hierarchy of another generation", uint64_t{0}, false);
    } else if (NumberedName(name, "data-", ".bin", n)) {
      const PackFile* pack = nullptr;
      for (const auto& p : m.packs)
        if (p.index == n) pack = &p;
      if (!pack) {
        fn(e.path(), "a pack file the model does not list", uint64_t{0}, false);
      } else {
        std::error_code ec2;
        uint64_t size = fs::file_size(e.path(), ec2);
        if (!ec2 && size > pack->bytes)
          fn(e.path(), "uncommitted bytes after a pack's end", pack->bytes, true);
      }
    }
  }
}
}  // namespace

core::Result<int> CleanLeftovers(const std::string& dir, const Metadata& m) {
  int removed = 0;
  std::string error;
  ForLeftovers(dir, m, [&](const fs::path& p, const char*, uint64_t keep, bool truncate) {
    std::error_code ec;
    if (truncate) {
      if (::truncate(p.c_str(), static_cast<off_t>(keep)) != 0 && error.empty())
        error = p.string() + ": cannot truncate: " + Errno();
    } else {
      fs::remove(p, ec);
      if (ec && error.empty()) error = p.string() + ": cannot remove: " + ec.message();
    }
    ++removed;
  });
  if (!error.empty()) return core::Error{error};
  if (removed) PW_TRY(FsyncDir(dir));
  return removed;
}

std::string TempDirOf(const std::string& model_dir, long pid) {
  return model_dir + ".tmp-" + std::to_string(pid);
}

core::Result<ModelLock> LockTempDir(const std::string& temp_dir) {
  return ModelLock::Acquire(temp_dir);
}

core::Result<std::vector<std::string>> RemoveStaleTempDirs(const std::string& model_dir) {
  std::vector<std::string> removed;
  fs::path model = fs::path(model_dir).lexically_normal();
  if (!model.has_filename()) model = model.parent_path();  // "a/m/" names "a/m"
  const std::string prefix = model.filename().string() + ".tmp-";
  fs::path parent = model.parent_path();
  if (parent.empty()) parent = ".";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(parent, ec)) {
    const std::string name = e.path().filename().string();
    uint64_t pid = 0;
    std::error_code ec2;
    if (!NumberedName(name, prefix, "", pid) || pid == 0 || pid > uint64_t(INT32_MAX) ||
        pid_t(pid) == ::getpid() || !fs::is_directory(fs::symlink_status(e.path(), ec2)))
      continue;
    // A process that exists (or that we may not signal) may still be building in it.
    if (::kill(pid_t(pid), 0) == 0 || errno != ESRCH) continue;
    // Its lock, when it has one, tells a live build in another PID namespace.
    const std::string lock = (e.path() / kLockFile).string();
    int fd = ::open(lock.c_str(), O_RDWR | O_CLOEXEC);
    if (fd < 0 && errno != ENOENT) continue;
    if (fd >= 0 && ::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd);
      continue;
    }
    fs::remove_all(e.path(), ec2);
    if (fd >= 0) ::close(fd);
    if (ec2)
      return Fail(e.path().string(),
                  ": cannot remove this temporary directory of a killed build: ", ec2.message());
    removed.push_back(name);
  }
  return removed;
}

std::vector<std::string> ListLeftovers(const std::string& dir, const Metadata& m) {
  std::vector<std::string> out;
  ForLeftovers(dir, m, [&](const fs::path& p, const char* what, uint64_t, bool) {
    out.push_back(p.filename().string() + ": " + what);
  });
  return out;
}

}  // namespace pw::octree
