#include "io/source.h"

#include <algorithm>
#include <cerrno>
#include <charconv>

#include <unistd.h>

namespace pw::io {

namespace {
constexpr size_t kBufferSize = 1 << 20;
}

core::Result<std::unique_ptr<Source>> Source::OpenFile(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return core::Fail(path, ": cannot open: ", std::strerror(errno));
  std::unique_ptr<Source> s(new Source());
  s->name_ = path;
  s->file_ = f;
  if (fseeko(f, 0, SEEK_END) != 0) return core::Fail(path, ": cannot seek: ", std::strerror(errno));
  off_t end = ftello(f);
  if (end < 0 || fseeko(f, 0, SEEK_SET) != 0)
    return core::Fail(path, ": cannot determine its size");
  s->size_ = static_cast<uint64_t>(end);
  s->storage_.resize(kBufferSize);
  s->buf_ = s->storage_.data();
  return s;
}

std::unique_ptr<Source> Source::OpenMemory(const void* data, size_t size, std::string name) {
  std::unique_ptr<Source> s(new Source());
  s->name_ = std::move(name);
  s->size_ = size;
  s->buf_ = static_cast<const char*>(data);
  s->len_ = size;
  return s;
}

Source::~Source() {
  if (file_) std::fclose(file_);
}

bool Source::Fill() {
  if (!file_) return false;
  base_ += len_;
  pos_ = 0;
  len_ = std::fread(storage_.data(), 1, storage_.size(), file_);
  return len_ > 0;
}

size_t Source::ReadSome(void* dst, size_t n) {
  char* d = static_cast<char*>(dst);
  size_t done = 0;
  while (done < n) {
    if (pos_ == len_ && !Fill()) break;
    size_t k = std::min(n - done, len_ - pos_);
    std::memcpy(d + done, buf_ + pos_, k);
    pos_ += k;
    done += k;
  }
  return done;
}

core::Error Source::Fail(uint64_t offset, std::string_view what) const {
  return core::Fail(name_, ": offset ", std::to_string(offset), ": ", std::string(what));
}

core::Status Source::ReadExact(void* dst, size_t n, std::string_view what) {
  uint64_t at = tell();
  size_t got = ReadSome(dst, n);
  if (got != n) {
    return Fail(at, std::string("truncated ") + std::string(what) + " (needs " + std::to_string(n) +
                        " bytes, " + std::to_string(got) + " left)");
  }
  return core::Ok();
}

core::Status Source::ReadAt(uint64_t offset, void* dst, size_t n, std::string_view what) const {
  if (offset > size_ || n > size_ - offset) {
    return Fail(offset, std::string("truncated ") + std::string(what) + " (needs " +
                            std::to_string(n) + " bytes, " +
                            std::to_string(offset > size_ ? 0 : size_ - offset) + " left)");
  }
  if (!file_) {
    std::memcpy(dst, buf_ + offset, n);
    return core::Ok();
  }
  auto* d = static_cast<char*>(dst);
  size_t done = 0;
  while (done < n) {
    ssize_t r = ::pread(fileno(file_), d + done, n - done, static_cast<off_t>(offset + done));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return Fail(offset + done, std::string("cannot read ") + std::string(what));
    done += static_cast<size_t>(r);
  }
  return core::Ok();
}

core::Status Source::Skip(uint64_t n, std::string_view what) {
  uint64_t at = tell();
  if (n > remaining()) {
    return Fail(at, std::string("truncated ") + std::string(what) + " (needs " + std::to_string(n) +
                        " bytes, " + std::to_string(remaining()) + " left)");
  }
  uint64_t target = at + n;
  if (target <= base_ + len_) {
    pos_ = static_cast<size_t>(target - base_);
    return core::Ok();
  }
  // File mode: seek.
  if (fseeko(file_, static_cast<off_t>(target), SEEK_SET) != 0) return Fail(at, "cannot seek");
  base_ = target;
  pos_ = len_ = 0;
  return core::Ok();
}

core::Status Source::SeekForward(uint64_t offset, std::string_view what) {
  if (offset < tell()) {
    return Fail(tell(), std::string(what) + " at offset " + std::to_string(offset) +
                            " lies inside the header");
  }
  return Skip(offset - tell(), what);
}

int Source::Peek() {
  if (pos_ == len_ && !Fill()) return -1;
  return static_cast<unsigned char>(buf_[pos_]);
}

core::Result<bool> Source::ReadLine(std::string& line, size_t max_len) {
  line.clear();
  bool any = false;
  while (true) {
    if (pos_ == len_ && !Fill()) break;
    any = true;
    const char* start = buf_ + pos_;
    const char* nl = static_cast<const char*>(std::memchr(start, '\n', len_ - pos_));
    size_t k = nl ? static_cast<size_t>(nl - start) : len_ - pos_;
    if (line.size() + k > max_len) return Fail(tell(), "line too long");
    line.append(start, k);
    pos_ += k;
    if (nl) {
      ++pos_;
      break;
    }
  }
  if (!any) return false;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return true;
}

std::string FormatDouble(double v) {
  char b[64];
  auto r = std::to_chars(b, b + sizeof b, v, std::chars_format::general);
  return std::string(b, r.ptr);
}

void SplitFields(std::string_view line, std::vector<std::string_view>& out, bool commas) {
  out.clear();
  size_t i = 0, n = line.size();
  auto sep = [&](char c) { return c == ' ' || c == '\t' || c == '\r' || (commas && c == ','); };
  while (i < n) {
    while (i < n && sep(line[i])) ++i;
    size_t j = i;
    while (j < n && !sep(line[j])) ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
}

bool ParseNumber(std::string_view s, double& v) {
  if (!s.empty() && s[0] == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

core::Result<bool> TokenStream::Next(std::string_view& tok) {
  while (idx_ == toks_.size()) {
    PW_TRY_ASSIGN(bool more, src_.ReadLine(line_));
    if (!more) return false;
    ++line_no_;
    SplitFields(line_, toks_);
    idx_ = 0;
  }
  tok = toks_[idx_++];
  return true;
}

}  // namespace pw::io
