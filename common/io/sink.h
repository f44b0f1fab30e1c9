// Internal to pw::io: the output file every writer streams into, core::AtomicFileWriter under
// the name the writers use. The data goes to "<path>.tmp"; Commit() syncs and renames it into
// place; destruction without Commit() removes the temporary file, so the target path never holds
// a partial file.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "core/file.h"
#include "core/result.h"
#include "io/writer.h"

namespace pw::io {

class Sink {
 public:
  static core::Result<std::unique_ptr<Sink>> Create(const std::string& path);

  const std::string& path() const { return file_.path(); }
  uint64_t tell() const { return file_.size(); }
  core::Status Write(const void* data, size_t n) { return file_.Write(data, n); }
  core::Status Write(std::string_view s) { return file_.Write(s); }
  // Overwrites bytes at an earlier offset (header rewrites); writing goes on at the end.
  core::Status WriteAt(uint64_t offset, const void* data, size_t n) {
    return file_.WriteAt(offset, data, n);
  }
  core::Status Commit() { return file_.Commit(); }

 private:
  Sink() = default;
  core::AtomicFileWriter file_;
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
