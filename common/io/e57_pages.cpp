#include "io/e57_pages.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

namespace pw::io::e57 {
namespace {

std::string Hex(uint64_t v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "0x%08llx", static_cast<unsigned long long>(v));
  return buf;
}

core::Status PreadAll(int fd, const std::string& path, uint64_t offset, uint8_t* out, size_t n) {
  size_t done = 0;
  while (done < n) {
    ssize_t r = ::pread(fd, out + done, n - done, static_cast<off_t>(offset + done));
    if (r < 0) {
      if (errno == EINTR) continue;
      return core::Fail(path, ": physical offset ", std::to_string(offset + done),
                        ": read failed: ", std::strerror(errno));
    }
    if (r == 0)
      return core::Fail(path, ": physical offset ", std::to_string(offset + done),
                        ": unexpected end of file (truncated)");
    done += static_cast<size_t>(r);
  }
  return core::Ok();
}

}  // namespace

void EncodeHeader(const FileHeader& h, uint8_t out[kHeaderSize]) {
  std::memcpy(out, kSignature, 8);
  StoreU32(out + 8, h.major);
  StoreU32(out + 12, h.minor);
  StoreU64(out + 16, h.file_physical_length);
  StoreU64(out + 24, h.xml_physical_offset);
  StoreU64(out + 32, h.xml_logical_length);
  StoreU64(out + 40, h.page_size);
}

PagedFile::~PagedFile() {
  if (fd_ >= 0) ::close(fd_);
}

core::Result<std::unique_ptr<PagedFile>> PagedFile::Open(const std::string& path) {
  std::unique_ptr<PagedFile> f(new PagedFile());
  f->path_ = path;
  f->fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (f->fd_ < 0) return core::Fail(path, ": cannot open: ", std::strerror(errno));
  struct stat st {};
  if (::fstat(f->fd_, &st) != 0) return core::Fail(path, ": cannot stat: ", std::strerror(errno));
  if (!S_ISREG(st.st_mode)) return core::Fail(path, ": not a regular file");
  const uint64_t size = static_cast<uint64_t>(st.st_size);
  if (size < kHeaderSize)
    return core::Fail(path, ": file is ", std::to_string(size),
                      " bytes, shorter than the 48-byte E57 header");
  uint8_t h[kHeaderSize];
  PW_TRY(PreadAll(f->fd_, path, 0, h, kHeaderSize));
  if (std::memcmp(h, kSignature, 8) != 0)
    return core::Fail(path, ": offset 0: not an E57 file (signature is not \"ASTM-E57\")");
  FileHeader& hd = f->header_;
  hd.major = LoadU32(h + 8);
  hd.minor = LoadU32(h + 12);
  hd.file_physical_length = LoadU64(h + 16);
  hd.xml_physical_offset = LoadU64(h + 24);
  hd.xml_logical_length = LoadU64(h + 32);
  hd.page_size = LoadU64(h + 40);
  if (hd.major != 1)
    return core::Fail(path, ": offset 8: unsupported E57 major version ", std::to_string(hd.major),
                      " (this reader knows version 1)");
  if (hd.page_size != kPageSize)
    return core::Fail(path, ": offset 40: unsupported page size ", std::to_string(hd.page_size),
                      " (E57 version 1 uses 1024)");
  if (hd.file_physical_length % kPageSize != 0 || hd.file_physical_length == 0)
    return core::Fail(path, ": offset 16: filePhysicalLength ",
                      std::to_string(hd.file_physical_length),
                      " is not a positive multiple of 1024");
  if (hd.file_physical_length > size)
    return core::Fail(path, ": offset 16: header declares filePhysicalLength ",
                      std::to_string(hd.file_physical_length), " but the file has ",
                      std::to_string(size), " bytes (truncated)");
  uint64_t xml_logical = 0;
  if (hd.xml_physical_offset >= hd.file_physical_length ||
      !PhysicalToLogical(hd.xml_physical_offset, &xml_logical))
    return core::Fail(path, ": offset 24: xmlPhysicalOffset ",
                      std::to_string(hd.xml_physical_offset),
                      " is outside the file's data bytes (file length ",
                      std::to_string(hd.file_physical_length), ")");
  if (hd.xml_logical_length > f->logical_length() - xml_logical)
    return core::Fail(path, ": offset 32: xmlLogicalLength ", std::to_string(hd.xml_logical_length),
                      " at xmlPhysicalOffset ", std::to_string(hd.xml_physical_offset),
                      " runs past the end of the file");
  uint8_t page0[kHeaderSize];
  PW_TRY(f->Read(0, page0, kHeaderSize));  // verifies the checksum of page 0
  return f;
}

core::Status PagedFile::VerifyPage(uint64_t page_index, const uint8_t* page) {
  uint64_t& slot = verified_[page_index % kVerifiedSlots];
  if (slot == page_index + 1) return core::Ok();
  uint32_t stored = LoadPageCrc(page);
  uint32_t computed = Crc32c(page, kPageData);
  if (stored != computed)
    return core::Fail(path_, ": page at physical offset ", std::to_string(page_index * kPageSize),
                      ": bad checksum (stored ", Hex(stored), ", computed ", Hex(computed), ")");
  slot = page_index + 1;
  return core::Ok();
}

core::Status PagedFile::Read(uint64_t logical, void* out, size_t n) {
  if (n == 0) return core::Ok();
  const uint64_t end_limit = logical_length();
  if (logical > end_limit || n > end_limit - logical)
    return core::Fail(path_, ": logical offset ", std::to_string(logical), " (physical ",
                      std::to_string(LogicalToPhysical(logical)), "): reading ", std::to_string(n),
                      " bytes runs past the end of the file (", std::to_string(end_limit),
                      " logical bytes)");
  auto* dst = static_cast<uint8_t*>(out);
  uint64_t page = logical / kPageData;
  uint64_t in_page = logical % kPageData;
  const uint64_t last_page = (logical + n - 1) / kPageData;
  constexpr uint64_t kMaxPagesPerRead = 128;
  while (n > 0) {
    const uint64_t pages = std::min<uint64_t>(last_page - page + 1, kMaxPagesPerRead);
    scratch_.resize(pages * kPageSize);
    PW_TRY(PreadAll(fd_, path_, page * kPageSize, scratch_.data(), scratch_.size()));
    for (uint64_t i = 0; i < pages && n > 0; ++i) {
      const uint8_t* pg = scratch_.data() + i * kPageSize;
      PW_TRY(VerifyPage(page + i, pg));
      size_t take = static_cast<size_t>(std::min<uint64_t>(kPageData - in_page, n));
      std::memcpy(dst, pg + in_page, take);
      dst += take;
      n -= take;
      in_page = 0;
    }
    page += pages;
  }
  return core::Ok();
}

}  // namespace pw::io::e57
