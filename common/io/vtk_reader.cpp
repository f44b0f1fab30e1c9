// VTK legacy POLYDATA: the POINTS section (ASCII, or BINARY big-endian float/double); every
// other section (VERTICES, POLYGONS, POINT_DATA, ...) is ignored. See docs/formats/vtk.md.
#include "io/vtk_reader.h"

#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <sstream>

namespace pw::io {
namespace {

constexpr std::string_view kMagic = "# vtk DataFile Version";

std::string Trim(const std::string& s) {
  size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

class VtkReader final : public PointReader {
 public:
  explicit VtkReader(std::unique_ptr<Source> src) : src_(std::move(src)) {}

  core::Status Open() {
    info_.path = src_->name();
    info_.format = "vtk";
    std::string line;
    PW_TRY(Line(line, "the version line"));
    if (line.rfind(kMagic, 0) != 0)
      return Fail("not a VTK legacy file (no \"# vtk DataFile Version\" line)");
    info_.format_version = Trim(line.substr(kMagic.size()));
    PW_TRY(Line(line, "the title line"));
    PW_TRY(Line(line, "the ASCII/BINARY line"));
    const std::string mode = Trim(line);
    if (mode == "ASCII")
      binary_ = false;
    else if (mode == "BINARY")
      binary_ = true;
    else
      return Fail("expected ASCII or BINARY, found \"" + mode.substr(0, 40) + "\"");
    do PW_TRY(Line(line, "the DATASET line"));
    while (Trim(line).empty());
    std::istringstream ds(line);
    std::string kw, type;
    ds >> kw >> type;
    if (kw != "DATASET")
      return Fail("expected DATASET, found \"" + Trim(line).substr(0, 40) + "\"");
    if (type != "POLYDATA")
      return Fail("dataset " + type.substr(0, 40) + " is not read (only POLYDATA points)");
    do PW_TRY(Line(line, "the POINTS line"));
    while (Trim(line).empty());
    std::istringstream ps(line);
    std::string n_str, vt;
    ps >> kw >> n_str >> vt;
    if (kw != "POINTS")
      return Fail("expected POINTS after DATASET POLYDATA, found \"" + kw.substr(0, 40) + "\"");
    auto [p, ec] = std::from_chars(n_str.data(), n_str.data() + n_str.size(), points_);
    if (ec != std::errc() || p != n_str.data() + n_str.size())
      return Fail("bad point count \"" + n_str.substr(0, 40) + "\"");
    if (vt == "float")
      size_ = 4;
    else if (vt == "double")
      size_ = 8;
    else
      return Fail("POINTS type \"" + vt.substr(0, 40) + "\" is not read (float or double)");
    // Every point needs at least 3 bytes (ASCII "0 0 0" is 6): a count larger than the file is
    // an error now, not an allocation.
    const uint64_t per = binary_ ? 3 * size_ : 3;
    if (points_ > src_->remaining() / per)
      return Fail("POINTS " + std::to_string(points_) + " do not fit in the " +
                  std::to_string(src_->remaining()) + " bytes left");
    info_.declared_points = points_;
    info_.count_known = true;
    info_.attributes = 0;
    return core::Ok();
  }

  const ScanInfo& info() const override { return info_; }
  uint64_t skipped() const override { return skipped_; }

  core::Result<size_t> Read(PointChunk& out, size_t max_points) override {
    out.clear();
    out.attributes = 0;
    if (failed_) return core::Fail(src_->name(), ": reading after an error");
    while (read_ < points_ && out.size() < max_points) {
      double v[3];
      for (double& x : v) {
        auto st = binary_ ? Binary(x) : Ascii(x);
        if (!st.ok()) {
          failed_ = true;
          return st.error();
        }
      }
      ++read_;
      const core::Vec3d q{v[0], v[1], v[2]};
      if (!core::IsFinite(q)) {
        ++skipped_;
        continue;
      }
      out.position.push_back(q);
    }
    return out.size();
  }

 private:
  core::Error Fail(const std::string& what) const {
    return core::Fail(src_->name(), ": offset ", std::to_string(src_->tell()), ": ", what);
  }
  core::Status Line(std::string& line, const char* what) {
    PW_TRY_ASSIGN(bool more, src_->ReadLine(line, 4096));
    if (!more) return Fail(std::string("file ends before ") + what);
    return core::Ok();
  }
  core::Status Binary(double& x) {
    unsigned char b[8];
    PW_TRY(src_->ReadExact(b, size_t(size_), "POINTS data"));
    if (size_ == 4) {
      uint32_t u = (uint32_t(b[0]) << 24) | (uint32_t(b[1]) << 16) | (uint32_t(b[2]) << 8) | b[3];
      x = double(std::bit_cast<float>(u));
    } else {
      uint64_t u = 0;
      for (int i = 0; i < 8; ++i) u = (u << 8) | b[i];
      x = std::bit_cast<double>(u);
    }
    return core::Ok();
  }
  core::Status Ascii(double& x) {
    for (;;) {
      while (pos_ < line_.size() && std::isspace(static_cast<unsigned char>(line_[pos_]))) ++pos_;
      if (pos_ < line_.size()) break;
      PW_TRY_ASSIGN(bool more, src_->ReadLine(line_, 1 << 20));
      if (!more)
        return Fail("file ends after " + std::to_string(read_) + " of " + std::to_string(points_) +
                    " points");
      pos_ = 0;
    }
    size_t e = pos_;
    while (e < line_.size() && !std::isspace(static_cast<unsigned char>(line_[e]))) ++e;
    const char* a = line_.data() + pos_;
    auto [p, ec] = std::from_chars(a, line_.data() + e, x);
    if (ec != std::errc() || p != line_.data() + e)
      return Fail("point " + std::to_string(read_) + ": bad number \"" +
                  line_.substr(pos_, std::min<size_t>(e - pos_, 40)) + "\"");
    pos_ = e;
    return core::Ok();
  }

  std::unique_ptr<Source> src_;
  ScanInfo info_;
  bool binary_ = false, failed_ = false;
  uint64_t points_ = 0, read_ = 0, skipped_ = 0, size_ = 4;
  std::string line_;
  size_t pos_ = 0;
};

}  // namespace

bool LooksLikeVtk(std::string_view head) { return head.starts_with(kMagic); }

core::Result<std::unique_ptr<PointReader>> OpenVtkReader(std::unique_ptr<Source> src) {
  auto r = std::make_unique<VtkReader>(std::move(src));
  PW_TRY(r->Open());
  return std::unique_ptr<PointReader>(std::move(r));
}

}  // namespace pw::io
