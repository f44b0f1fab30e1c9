#include "io/sink.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace pw::io {

core::Result<std::unique_ptr<Sink>> Sink::Create(const std::string& path) {
  std::unique_ptr<Sink> s(new Sink());
  s->path_ = path;
  s->tmp_ = path + ".tmp";
  s->f_ = std::fopen(s->tmp_.c_str(), "wb");
  if (!s->f_) return core::Fail(s->tmp_, ": cannot create: ", std::strerror(errno));
  return s;
}

Sink::~Sink() {
  if (f_) std::fclose(f_);
  if (!committed_) std::remove(tmp_.c_str());
}

core::Error Sink::Fail(const std::string& what) const {
  return core::Fail(tmp_, ": offset ", std::to_string(written_), ": ", what, ": ",
                    std::strerror(errno));
}

core::Status Sink::Write(const void* data, size_t n) {
  if (!f_) return core::Fail(tmp_, ": write after close");
  if (n && std::fwrite(data, 1, n, f_) != n) return Fail("write failed");
  written_ += n;
  return core::Ok();
}

core::Status Sink::WriteAt(uint64_t offset, const void* data, size_t n) {
  if (!f_) return core::Fail(tmp_, ": write after close");
  if (fseeko(f_, static_cast<off_t>(offset), SEEK_SET) != 0) return Fail("seek failed");
  if (n && std::fwrite(data, 1, n, f_) != n) return Fail("write failed");
  if (fseeko(f_, 0, SEEK_END) != 0) return Fail("seek failed");
  return core::Ok();
}

core::Status Sink::Commit() {
  if (!f_) return core::Fail(tmp_, ": closed twice");
  bool ok = std::fflush(f_) == 0 && fsync(fileno(f_)) == 0;
  int e = errno;
  ok = (std::fclose(f_) == 0) && ok;
  f_ = nullptr;
  if (!ok) {
    errno = e;
    return Fail("flush failed");
  }
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0)
    return core::Fail(path_, ": cannot rename ", tmp_, " into place: ", std::strerror(errno));
  committed_ = true;
  return core::Ok();
}

}  // namespace pw::io
