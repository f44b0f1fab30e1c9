// Format dispatch: OpenPointReader (magic first, extension second), ReadAll, CreatePointWriter.
#include <algorithm>
#include <cctype>

#include "io/e57_reader.h"
#include "io/e57_writer.h"
#include "io/pcd_writer.h"
#include "io/reader.h"
#include "io/sink.h"
#include "io/source.h"
#include "io/vtk_reader.h"
#include "io/writer.h"

namespace pw::io {
namespace {

std::string Extension(const std::string& path) {
  size_t slash = path.find_last_of('/');
  size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string e = path.substr(dot + 1);
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

bool StartsWith(const char* buf, size_t n, std::string_view s) {
  return n >= s.size() && std::string_view(buf, s.size()) == s;
}

// True when the text starts like a PCD header (comments, then a PCD keyword).
bool LooksLikePcd(const char* buf, size_t n) {
  std::string_view t(buf, n);
  size_t i = 0;
  while (i < t.size()) {
    size_t e = t.find('\n', i);
    std::string_view line = t.substr(i, e == std::string_view::npos ? t.size() - i : e - i);
    if (line.empty() || line[0] == '#') {
      if (line.find(".PCD") != std::string_view::npos) return true;
      if (e == std::string_view::npos) return false;
      i = e + 1;
      continue;
    }
    return line.starts_with("VERSION") || line.starts_with("FIELDS");
  }
  return false;
}

}  // namespace

core::Result<std::unique_ptr<PointReader>> OpenPointReader(const std::string& path) {
  PW_TRY_ASSIGN(auto src, Source::OpenFile(path));
  char head[512];
  size_t n = src->ReadSome(head, sizeof head);
  // Re-open so that the reader starts at offset 0 (sources are forward-only).
  PW_TRY_ASSIGN(src, Source::OpenFile(path));
  if (n == 0) return core::Fail(path, ": offset 0: empty file");
  std::string ext = Extension(path);
  if (StartsWith(head, n, "ply\n") || StartsWith(head, n, "ply\r\n"))
    return OpenPlyReader(std::move(src));
  if (StartsWith(head, n, "LASF")) return OpenLasReader(std::move(src));
  if (StartsWith(head, n, "PWRTPI")) return OpenRtpiReader(std::move(src));
  if (StartsWith(head, n, "ASTM-E57")) return OpenE57Reader(path);
  if (LooksLikePcd(head, n)) return OpenPcdReader(std::move(src));
  if (LooksLikeVtk(std::string_view(head, n)) || ext == "vtk") return OpenVtkReader(std::move(src));
  if (ext == "ply") return OpenPlyReader(std::move(src));  // gives the "not a PLY file" error
  if (ext == "las" || ext == "laz") return OpenLasReader(std::move(src));
  if (ext == "rtpi") return OpenRtpiReader(std::move(src));
  if (ext == "e57") return OpenE57Reader(path);
  if (ext == "pcd") return OpenPcdReader(std::move(src));
  if (ext == "pts") return OpenPtsReader(std::move(src));
  if (ext == "ptx") return OpenPtxReader(std::move(src));
  if (ext == "xyz" || ext == "txt" || ext == "csv") return OpenXyzReader(std::move(src));
  return core::Fail(path, ": offset 0: unknown point format (no known magic, extension \"", ext,
                    "\"); supported: ply, pcd, las, laz, pts, ptx, xyz/txt, e57, rtpi, vtk");
}

core::Result<PointChunk> ReadAll(const std::string& path) {
  PW_TRY_ASSIGN(auto reader, OpenPointReader(path));
  PointChunk all, part;
  all.attributes = reader->info().attributes;
  while (true) {
    PW_TRY_ASSIGN(size_t n, reader->Read(part, 1 << 20));
    if (n == 0) break;
    for (size_t i = 0; i < part.size(); ++i) all.append_from(part, i);
  }
  return all;
}

core::Result<std::unique_ptr<PointWriter>> CreatePointWriter(const std::string& path,
                                                             const WriterOptions& options) {
  std::string ext = Extension(path);
  if (ext == "ply") return CreatePlyWriter(path, options);
  if (ext == "las") return CreateLasWriter(path, options);
  if (ext == "rtpi") return CreateRtpiWriter(path, options);
  if (ext == "xyz") return CreateXyzWriter(path, options);
  if (ext == "e57") return CreateE57Writer(path, options);
  if (ext == "laz") return CreateLazWriter(path, options);
  if (ext == "pcd") return CreatePcdWriter(path, options);
  return core::Fail(path, ": unknown output format \"", ext,
                    "\"; supported: ply, las, laz, rtpi, xyz, e57, pcd");
}

}  // namespace pw::io
