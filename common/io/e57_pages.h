// E57 (ASTM E2807) physical layer: the 48-byte file header, 1024-byte pages with a CRC-32C
// checksum, and logical <-> physical offset translation. See docs/formats/e57.md.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/crc32c.h"
#include "core/result.h"

namespace pw::io::e57 {

inline constexpr uint64_t kPageSize = 1024;  // physical bytes per page
inline constexpr uint64_t kPageData = 1020;  // logical bytes per page (the rest is the CRC)
inline constexpr uint64_t kHeaderSize = 48;
inline constexpr char kSignature[8] = {'A', 'S', 'T', 'M', '-', 'E', '5', '7'};

// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78, init and xor-out 0xFFFFFFFF).
using core::Crc32c;  // E57 pages use the standard CRC-32C (Castagnoli)

inline uint64_t LogicalToPhysical(uint64_t logical) {
  return logical / kPageData * kPageSize + logical % kPageData;
}
// False when `physical` points into a page's checksum bytes.
inline bool PhysicalToLogical(uint64_t physical, uint64_t* logical) {
  if (physical % kPageSize >= kPageData) return false;
  *logical = physical / kPageSize * kPageData + physical % kPageSize;
  return true;
}

struct FileHeader {
  uint32_t major = 1;
  uint32_t minor = 0;
  uint64_t file_physical_length = 0;
  uint64_t xml_physical_offset = 0;
  uint64_t xml_logical_length = 0;
  uint64_t page_size = kPageSize;
};

void EncodeHeader(const FileHeader& h, uint8_t out[kHeaderSize]);

// Little-endian helpers.
inline uint16_t LoadU16(const uint8_t* p) { return uint16_t(p[0] | (p[1] << 8)); }
inline uint32_t LoadU32(const uint8_t* p) {
  return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}
inline uint64_t LoadU64(const uint8_t* p) { return LoadU32(p) | uint64_t(LoadU32(p + 4)) << 32; }
inline void StoreU16(uint8_t* p, uint16_t v) {
  p[0] = uint8_t(v);
  p[1] = uint8_t(v >> 8);
}
inline void StoreU32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = uint8_t(v >> (8 * i));
}
inline void StoreU64(uint8_t* p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = uint8_t(v >> (8 * i));
}

// The checksum is stored after the 1020 data bytes in big-endian byte order (as the reference
// implementation writes it).
inline uint32_t LoadPageCrc(const uint8_t* page) {
  return uint32_t(page[1020]) << 24 | uint32_t(page[1021]) << 16 | uint32_t(page[1022]) << 8 |
         uint32_t(page[1023]);
}
inline void StorePageCrc(uint8_t* page) {
  uint32_t c = Crc32c(page, kPageData);
  page[1020] = uint8_t(c >> 24);
  page[1021] = uint8_t(c >> 16);
  page[1022] = uint8_t(c >> 8);
  page[1023] = uint8_t(c);
}

// Read access to the logical byte stream of an E57 file. Every page is checksummed before its
// bytes are used; recently verified pages are remembered so that re-reads stay cheap.
class PagedFile {
 public:
  // Opens the file, validates the header (signature, version, page size, lengths) and the
  // checksum of page 0.
  static core::Result<std::unique_ptr<PagedFile>> Open(const std::string& path);
  ~PagedFile();
  PagedFile(const PagedFile&) = delete;
  PagedFile& operator=(const PagedFile&) = delete;

  const std::string& path() const { return path_; }
  const FileHeader& header() const { return header_; }
  uint64_t logical_length() const { return header_.file_physical_length / kPageSize * kPageData; }

  // Reads n bytes starting at a logical offset. Errors name the file, the offset and the problem.
  core::Status Read(uint64_t logical, void* out, size_t n);

 private:
  PagedFile() = default;
  core::Status VerifyPage(uint64_t page_index, const uint8_t* page);

  std::string path_;
  int fd_ = -1;
  FileHeader header_;
  std::vector<uint8_t> scratch_;
  static constexpr size_t kVerifiedSlots = 4096;
  std::array<uint64_t, kVerifiedSlots> verified_{};  // page index + 1, direct mapped
};

}  // namespace pw::io::e57
