// Internal to pw::io: a forward-only buffered byte source over a file or a memory buffer, with
// the offset bookkeeping every reader needs for its error messages, and the readers' openers.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/bytes.h"
#include "core/result.h"
#include "io/reader.h"

namespace pw::io {

class Source {
 public:
  static core::Result<std::unique_ptr<Source>> OpenFile(const std::string& path);
  // `data` must outlive the source (used by the fuzzers and by tests).
  static std::unique_ptr<Source> OpenMemory(const void* data, size_t size, std::string name);
  ~Source();
  Source(const Source&) = delete;
  Source& operator=(const Source&) = delete;

  const std::string& name() const { return name_; }
  uint64_t size() const { return size_; }
  uint64_t tell() const { return base_ + pos_; }
  uint64_t remaining() const { return size_ - tell(); }

  // Copies up to n bytes; returns how many were available.
  size_t ReadSome(void* dst, size_t n);
  // Exactly n bytes or an error "<name>: offset <o>: truncated <what> (needs n bytes, m left)".
  core::Status ReadExact(void* dst, size_t n, std::string_view what);
  // Skips n bytes forward (error when the file ends first).
  core::Status Skip(uint64_t n, std::string_view what);
  // Moves forward to an absolute offset (error when it lies behind or past the end).
  core::Status SeekForward(uint64_t offset, std::string_view what);
  // Reads one line without its "\n" or "\r\n"; false at the end of the data. Lines longer
  // than max_len give an error.
  core::Result<bool> ReadLine(std::string& line, size_t max_len = 1 << 20);
  // Peeks at the next byte (-1 at the end).
  int Peek();
  // Copies n bytes at an absolute offset without moving the read position (LAZ chunk tables
  // at the end of the file); an error when they lie past the end.
  core::Status ReadAt(uint64_t offset, void* dst, size_t n, std::string_view what) const;

  core::Error Fail(uint64_t offset, std::string_view what) const;

 private:
  Source() = default;
  bool Fill();  // refills the buffer in file mode; false at EOF

  std::string name_;
  std::FILE* file_ = nullptr;
  uint64_t size_ = 0;
  uint64_t base_ = 0;  // file offset of buf_[0]
  std::vector<char> storage_;
  const char* buf_ = nullptr;
  size_t len_ = 0, pos_ = 0;
};

using core::LoadLE;  // core/bytes.h

// The readers (one per format), over any source.
core::Result<std::unique_ptr<PointReader>> OpenPlyReader(std::unique_ptr<Source> src);
core::Result<std::unique_ptr<PointReader>> OpenPcdReader(std::unique_ptr<Source> src);
core::Result<std::unique_ptr<PointReader>> OpenLasReader(std::unique_ptr<Source> src);
core::Result<std::unique_ptr<PointReader>> OpenPtsReader(std::unique_ptr<Source> src);
core::Result<std::unique_ptr<PointReader>> OpenXyzReader(std::unique_ptr<Source> src);
core::Result<std::unique_ptr<PointReader>> OpenPtxReader(std::unique_ptr<Source> src);
core::Result<std::unique_ptr<PointReader>> OpenRtpiReader(std::unique_ptr<Source> src);

// LZF (liblzf format, used by PCD binary_compressed); false on malformed input or when the
// output is not exactly out_size bytes.
bool LzfDecompress(const unsigned char* in, size_t in_size, unsigned char* out, size_t out_size);

// Text helpers shared by the ASCII formats.
std::string FormatDouble(double v);  // shortest round-trip form
// Splits on spaces, tabs (and commas when `commas`); empty fields are dropped.
void SplitFields(std::string_view line, std::vector<std::string_view>& out, bool commas = false);
// A full-field number ("1", "-2.5e3", "+4", "nan", "inf"); false when it is not one.
bool ParseNumber(std::string_view s, double& v);
// Reads the next whitespace-separated token across lines (for ASCII PLY/PCD bodies).
class TokenStream {
 public:
  TokenStream(Source& src, uint64_t first_line) : src_(src), line_no_(first_line) {}
  // False at the end of the data.
  core::Result<bool> Next(std::string_view& tok);
  uint64_t line() const { return line_no_; }

 private:
  Source& src_;
  uint64_t line_no_;  // number of the line last read
  std::string line_;
  std::vector<std::string_view> toks_;
  size_t idx_ = 0;
};

}  // namespace pw::io
