// Whole-file reads and crash-safe whole-file writes, the one implementation every module uses.
#pragma once

#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.h"

namespace pw::core {

// Reads the whole file; errors name the file and the system's reason.
Result<std::string> ReadWholeFile(const std::string& path);

// Writes `data` to `path` and fsyncs the file (not its directory); no rename.
Status WriteFileDurable(const std::string& path, const void* data, size_t n);

// Fsyncs a directory so that a rename inside it survives a power cut.
Status FsyncDir(const std::string& dir);

// Writes the concatenation of `parts` to "<path>.tmp", fsyncs it, renames it over `path` and
// fsyncs the directory: a reader sees the old file or the new one, never a partial one. On any
// failure (disk full included) the temporary is removed, the old file is left as it was, and the
// error names the file.
Status WriteFileAtomic(const std::string& path, std::span<const std::string_view> parts);
Status WriteFileAtomic(const std::string& path, std::string_view data);
Status WriteFileAtomic(const std::string& path, std::initializer_list<std::string_view> parts);

// The streaming form of WriteFileAtomic, for files too large to hold in memory: the bytes go to
// "<path>.tmp" as they are written, and only Commit() (fsync, rename over `path`, fsync of the
// directory) makes them visible at `path`. Destruction without a successful Commit() removes the
// temporary, so `path` holds the old file or the whole new one, never a partial one. Appends are
// buffered; WriteAt and ReadAt reach bytes already written (header rewrites, page patches). Every
// error is one line naming the temporary (with the offset for writes) or, for the rename, `path`.
class AtomicFileWriter {
 public:
  AtomicFileWriter() = default;
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  // Creates (truncates) the temporary; call once.
  Status Open(const std::string& path);
  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return tmp_; }
  bool is_open() const { return fd_ >= 0; }
  // Bytes appended so far: the end of the file.
  uint64_t size() const { return size_; }

  Status Write(const void* data, size_t n);
  Status Write(std::string_view s) { return Write(s.data(), s.size()); }
  // Overwrites bytes in [0, size()); the next Write still appends at size().
  Status WriteAt(uint64_t offset, const void* data, size_t n);
  // Reads back bytes in [0, size()).
  Status ReadAt(uint64_t offset, void* data, size_t n);
  Status Commit();

 private:
  Status Flush();
  Status PutAt(uint64_t offset, const char* p, size_t n);
  void Discard();

  std::string path_, tmp_;
  int fd_ = -1;
  uint64_t size_ = 0;     // logical end, buffered bytes included
  uint64_t flushed_ = 0;  // bytes already handed to the kernel
  std::vector<char> buf_;
};

}  // namespace pw::core
