// Internal to pw::io: the temporary output file every writer streams into. The data goes to
// "<path>.tmp"; Commit() flushes, syncs and renames it into place; destruction without Commit()
// removes the temporary file, so the target path never holds a partial file.
#pragma once

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <string_view>

#include "core/result.h"
#include "io/writer.h"

namespace pw::io {

class Sink {
 public:
  static core::Result<std::unique_ptr<Sink>> Create(const std::string& path);
  ~Sink();
  Sink(const Sink&) = delete;
  Sink& operator=(const Sink&) = delete;

  const std::string& path() const { return path_; }
  uint64_t tell() const { return written_; }
  core::Status Write(const void* data, size_t n);
  core::Status Write(std::string_view s) { return Write(s.data(), s.size()); }
  // Overwrites bytes at an earlier offset (header rewrites), then returns to the end.
  core::Status WriteAt(uint64_t offset, const void* data, size_t n);
  core::Status Commit();

 private:
  Sink() = default;
  core::Error Fail(const std::string& what) const;
  std::string path_, tmp_;
  std::FILE* f_ = nullptr;
  uint64_t written_ = 0;
  bool committed_ = false;
};

// The writers (one per format); CreatePointWriter picks one by extension.
core::Result<std::unique_ptr<PointWriter>> CreatePlyWriter(const std::string& path,
                                                           const WriterOptions& o);
core::Result<std::unique_ptr<PointWriter>> CreateLasWriter(const std::string& path,
                                                           const WriterOptions& o);
// LAS 1.2 point format 0/2 (2 with colour), LAZ compressor 2.
core::Result<std::unique_ptr<PointWriter>> CreateLazWriter(const std::string& path,
                                                           const WriterOptions& o);
core::Result<std::unique_ptr<PointWriter>> CreateRtpiWriter(const std::string& path,
                                                            const WriterOptions& o);
core::Result<std::unique_ptr<PointWriter>> CreateXyzWriter(const std::string& path,
                                                           const WriterOptions& o);

}  // namespace pw::io
