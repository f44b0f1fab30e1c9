// Files of a model directory: durable writes, the commit (atomic rename of model.json), the
// writer lock, pack files, and the cleanup of what an interrupted update left behind.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "core/file.h"
#include "core/result.h"
#include "octree/model.h"

namespace pw::octree {

// Whole-file reads and durable writes are core's (core/file.h), used here by name.
using core::FsyncDir;
using core::ReadWholeFile;
using core::WriteFileDurable;

// Reads a node's bytes from an open pack file and checks their CRC-32C.
core::Result<std::vector<uint8_t>> ReadNodeBytes(int fd, const Node& n, const std::string& where,
                                                 bool check = true,
                                                 uint64_t max_bytes = UINT64_MAX);

// Version 3: reads records [first, first + count) of a node (first and the end at block
// boundaries or the node's end) and checks the CRC-32C of each block. A damaged block is an
// error naming the file, the node and the block.
core::Result<std::vector<uint8_t>> ReadNodeBlocks(int fd, const Node& n, const std::string& where,
                                                  uint32_t block_records, size_t record_bytes,
                                                  uint64_t first, uint64_t count);

// An exclusive advisory lock on <dir>/lock, held for the life of the object.
class ModelLock {
 public:
  static core::Result<ModelLock> Acquire(const std::string& dir);
  ModelLock(ModelLock&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  ModelLock& operator=(ModelLock&&) = delete;
  ~ModelLock();

 private:
  explicit ModelLock(int fd) : fd_(fd) {}
  int fd_ = -1;
};

// Appends node data to one pack file from several threads (pwrite at reserved offsets).
class PackWriter {
 public:
  // Opens <dir>/data-<index>.bin, truncating it to `committed` bytes (its committed length).
  static core::Result<PackWriter> Open(const std::string& dir, uint32_t index, uint64_t committed);
  PackWriter(PackWriter&& o) noexcept;
  PackWriter& operator=(PackWriter&&) = delete;
  ~PackWriter();
  // Returns the offset the bytes were written at.
  core::Result<uint64_t> Append(const void* data, size_t n);
  // For data written in pieces: reserves n bytes at the end, then WriteAt fills them.
  uint64_t Reserve(uint64_t n) { return end_.fetch_add(n); }
  core::Status WriteAt(uint64_t offset, const void* data, size_t n);
  core::Status Sync();
  uint32_t index() const { return index_; }
  uint64_t size() const { return end_.load(); }
  int fd() const { return fd_; }

 private:
  PackWriter(int fd, uint32_t index, uint64_t end, std::string path)
      : fd_(fd), index_(index), end_(end), path_(std::move(path)) {}
  int fd_ = -1;
  uint32_t index_ = 0;
  std::atomic<uint64_t> end_{0};
  std::string path_;
};

// Fault injection for the crash tests: when the environment variable PW_FAULT_COMMIT_STEP names
// `step`, the process kills itself with SIGKILL there (as a power cut would stop it), or stops
// itself with SIGSTOP when PW_FAULT_COMMIT_ACTION is "stop" (so that a test can look at it and
// let it go on); otherwise nothing happens. The steps, in protocol order: "pack-fsync" (after
// the pack fsync), "hierarchy" (after the hierarchy file is written), "before-rename" (after
// model.json.tmp is written), "after-rename" (model.json replaced, the directory not yet open),
// "before-dir-fsync" (the directory open, its fsync not yet issued) (docs/formats/model.md,
// "Updates").
void CommitFaultPoint(const char* step);

// Writes hierarchy-<m.generation>.bin and model.json (fills m's hierarchy fields and
// node_count), each fsynced, then renames model.json.tmp over model.json and fsyncs the
// directory: the rename is the commit point.
core::Status CommitGeneration(const std::string& dir, Metadata& m, const std::vector<Node>& nodes);

// Removes what no committed state refers to: model.json.tmp, hierarchy files of other
// generations, pack files not listed, and bytes after a pack's committed length. Only a
// writer holding the lock may call it. Returns the number of leftovers removed.
core::Result<int> CleanLeftovers(const std::string& dir, const Metadata& m);

// Lists leftovers without touching them (for oct-verify's report).
std::vector<std::string> ListLeftovers(const std::string& dir, const Metadata& m);

// The name of the directory an oct-gen of process `pid` builds `model_dir` in, beside it:
// "<model_dir>.tmp-<pid>".
std::string TempDirOf(const std::string& model_dir, long pid);

// Held by a build for the life of its temporary directory (a flock on its `lock` file), so that
// another process can tell a live build's directory from one a killed build left.
core::Result<ModelLock> LockTempDir(const std::string& temp_dir);

// Removes the "<model_dir>.tmp-<pid>" directories of builds that no longer run: the process
// `pid` does not exist and nobody holds the directory's lock. A live build's directory (its
// process exists, or its lock is held, e.g. by a process in another PID namespace) and this
// process's own are never touched. Returns the names removed (without their parent directory).
core::Result<std::vector<std::string>> RemoveStaleTempDirs(const std::string& model_dir);

}  // namespace pw::octree
