// PTX (Leica ASCII grid scans with per-scan transforms) reader: docs/formats/ptx.md.
#include <charconv>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include "io/source.h"

namespace pw::io {
namespace {

constexpr uint64_t kMaxScanPoints = uint64_t{1} << 40;

class PtxReader : public PointReader {
 public:
  explicit PtxReader(std::unique_ptr<Source> src) : src_(std::move(src)) {}

  const ScanInfo& info() const override { return info_; }
  uint64_t skipped() const override { return skipped_; }

  core::Status Open() {
    info_.path = src_->name();
    info_.format = "ptx";
    info_.format_version = "";
    PW_TRY_ASSIGN(bool got, ReadHeader());
    if (!got) return Fail("empty PTX file (no scan header)");
    info_.declared_points = left_;
    // The first point line fixes the columns for the whole file.
    if (left_ > 0) {
      PW_TRY_ASSIGN(bool line, NextLine());
      if (!line) return TooFew();
      Split();
      if (fields_.size() != 3 && fields_.size() != 4 && fields_.size() != 7) {
        return Fail(std::to_string(fields_.size()) +
                    " columns; expected x y z [intensity [r g b]] (3, 4 or 7 columns)");
      }
      columns_ = fields_.size();
      pending_ = true;
    }
    info_.attributes = kRowCol;
    if (columns_ >= 4) info_.attributes |= kIntensity;
    if (columns_ == 7) info_.attributes |= kColor;
    return core::Ok();
  }

  core::Result<size_t> Read(PointChunk& out, size_t max_points) override {
    out.clear();
    out.attributes = info_.attributes;
    if (failed_) return core::Fail(src_->name(), ": reading after an error");
    auto r = ReadImpl(out, max_points);
    if (!r.ok()) failed_ = true;
    return r;
  }

 private:
  core::Error Fail(const std::string& what) const {
    return core::Fail(src_->name(), ": line ", std::to_string(line_no_), ": ", what);
  }
  core::Error TooFew() const {
    return core::Fail(src_->name(), ": line ", std::to_string(line_no_), ": scan ",
                      std::to_string(scan_), " ends after ", std::to_string(index_), " of its ",
                      std::to_string(rows_ * cols_), " points (", std::to_string(cols_),
                      " columns x ", std::to_string(rows_), " rows)");
  }

  // Next line that is not blank; false at the end of the file.
  core::Result<bool> NextLine() {
    while (true) {
      PW_TRY_ASSIGN(bool got, src_->ReadLine(line_, 1 << 16));
      if (!got) return false;
      ++line_no_;
      if (line_.find_first_not_of(" \t\r") != std::string::npos) return true;
    }
  }

  void Split() {
    fields_.clear();
    std::string_view s(line_);
    size_t i = 0;
    while (i < s.size()) {
      while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r')) ++i;
      size_t j = i;
      while (j < s.size() && s[j] != ' ' && s[j] != '\t' && s[j] != '\r') ++j;
      if (j > i) fields_.push_back(s.substr(i, j - i));
      i = j;
    }
  }

  core::Result<double> Number(std::string_view t, const char* what) const {
    double v = 0;
    auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (ec != std::errc() || p != t.data() + t.size())
      return Fail(std::string(what) + " \"" + std::string(t) + "\" is not a number");
    if (!std::isfinite(v)) return Fail(std::string(what) + " is not finite");
    return v;
  }

  // A header line of exactly n numbers.
  core::Status Numbers(size_t n, const char* what, double* out) {
    PW_TRY_ASSIGN(bool got, NextLine());
    if (!got) return Fail(std::string("the scan header ends before its ") + what);
    Split();
    if (fields_.size() != n) {
      return Fail(std::string(what) + ": " + std::to_string(fields_.size()) +
                  " numbers, expected " + std::to_string(n));
    }
    for (size_t k = 0; k < n; ++k) {
      PW_TRY_ASSIGN(out[k], Number(fields_[k], what));
    }
    return core::Ok();
  }

  core::Result<uint64_t> Count(const char* what) {
    Split();
    uint64_t v = 0;
    const std::string_view t = fields_.empty() ? std::string_view() : fields_[0];
    auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (fields_.size() != 1 || ec != std::errc() || p != t.data() + t.size() || v == 0 ||
        v > kMaxScanPoints) {
      return Fail(std::string("expected the scan's number of ") + what +
                  " (a positive integer), got \"" + line_ + "\"");
    }
    return v;
  }

  // The 10-line scan header: columns, rows, scanner position and axes, the 4x4 transform.
  // False at a clean end of the file.
  core::Result<bool> ReadHeader() {
    PW_TRY_ASSIGN(bool got, NextLine());
    if (!got) return false;
    PW_TRY_ASSIGN(cols_, Count("columns"));
    PW_TRY_ASSIGN(got, NextLine());
    if (!got) return Fail("the scan header ends before its number of rows");
    PW_TRY_ASSIGN(rows_, Count("rows"));
    if (cols_ > kMaxScanPoints / rows_) return Fail("the scan has more than 2^40 points");
    double ignored[3];
    PW_TRY(Numbers(3, "scanner position", ignored));
    PW_TRY(Numbers(3, "scanner x axis", ignored));
    PW_TRY(Numbers(3, "scanner y axis", ignored));
    PW_TRY(Numbers(3, "scanner z axis", ignored));
    double m[4][4];
    for (int r = 0; r < 4; ++r) {
      PW_TRY(Numbers(4, "transformation matrix row", m[r]));
    }
    if (std::abs(m[0][3]) > 1e-9 || std::abs(m[1][3]) > 1e-9 || std::abs(m[2][3]) > 1e-9 ||
        std::abs(m[3][3] - 1) > 1e-9) {
      return Fail("the transformation matrix's last column is not 0 0 0 1 (not a rigid transform)");
    }
    // world = local * M (row vectors): rotation R = the upper 3x3 transposed, t = the last row.
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) rot_[i][j] = m[j][i];
    t_ = {m[3][0], m[3][1], m[3][2]};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        double dot = 0;
        for (int k = 0; k < 3; ++k) dot += rot_[k][i] * rot_[k][j];
        if (std::abs(dot - (i == j ? 1.0 : 0.0)) > 1e-3)
          return Fail("the transformation matrix's rotation is not orthonormal");
      }
    ScanDesc d;
    d.name = "scan " + std::to_string(info_.scans.size());
    d.points = rows_ * cols_;
    d.pose = PoseOf();
    info_.scans.push_back(d);
    scan_ = info_.scans.size() - 1;
    left_ = rows_ * cols_;
    index_ = 0;
    return true;
  }

  Pose PoseOf() const {
    const auto& r = rot_;
    Pose p;
    const double tr = r[0][0] + r[1][1] + r[2][2];
    if (tr > 0) {
      const double s = std::sqrt(tr + 1) * 2;
      p.qw = s / 4;
      p.qx = (r[2][1] - r[1][2]) / s;
      p.qy = (r[0][2] - r[2][0]) / s;
      p.qz = (r[1][0] - r[0][1]) / s;
    } else if (r[0][0] > r[1][1] && r[0][0] > r[2][2]) {
      const double s = std::sqrt(1 + r[0][0] - r[1][1] - r[2][2]) * 2;
      p.qw = (r[2][1] - r[1][2]) / s;
      p.qx = s / 4;
      p.qy = (r[0][1] + r[1][0]) / s;
      p.qz = (r[0][2] + r[2][0]) / s;
    } else if (r[1][1] > r[2][2]) {
      const double s = std::sqrt(1 + r[1][1] - r[0][0] - r[2][2]) * 2;
      p.qw = (r[0][2] - r[2][0]) / s;
      p.qx = (r[0][1] + r[1][0]) / s;
      p.qy = s / 4;
      p.qz = (r[1][2] + r[2][1]) / s;
    } else {
      const double s = std::sqrt(1 + r[2][2] - r[0][0] - r[1][1]) * 2;
      p.qw = (r[1][0] - r[0][1]) / s;
      p.qx = (r[0][2] + r[2][0]) / s;
      p.qy = (r[1][2] + r[2][1]) / s;
      p.qz = s / 4;
    }
    p.t = t_;
    return p;
  }

  core::Result<size_t> ReadImpl(PointChunk& out, size_t max_points) {
    size_t n = 0;
    while (n < max_points) {
      if (left_ == 0) {
        PW_TRY_ASSIGN(bool more, ReadHeader());
        if (!more) break;
        continue;
      }
      if (!pending_) {
        PW_TRY_ASSIGN(bool got, NextLine());
        if (!got) return TooFew();
        Split();
      }
      pending_ = false;
      if (fields_.size() != columns_) {
        if (fields_.size() == 1 && index_ > 0) return TooFew();  // the next scan's header
        return Fail(std::to_string(fields_.size()) + " columns, the file's first point has " +
                    std::to_string(columns_));
      }
      double v[7];
      for (size_t k = 0; k < columns_; ++k) {
        PW_TRY_ASSIGN(v[k], Number(fields_[k], "value"));
      }
      const uint64_t i = index_++;
      --left_;
      if (v[0] == 0 && v[1] == 0 && v[2] == 0) {  // no return
        ++skipped_;
        continue;
      }
      core::Vec3d w;
      w.x = rot_[0][0] * v[0] + rot_[0][1] * v[1] + rot_[0][2] * v[2] + t_.x;
      w.y = rot_[1][0] * v[0] + rot_[1][1] * v[1] + rot_[1][2] * v[2] + t_.y;
      w.z = rot_[2][0] * v[0] + rot_[2][1] * v[1] + rot_[2][2] * v[2] + t_.z;
      out.position.push_back(w);
      out.row.push_back(static_cast<int32_t>(i % rows_));
      out.col.push_back(static_cast<int32_t>(i / rows_));
      if (columns_ >= 4) {
        if (v[3] < 0 || v[3] > 1)
          return Fail("intensity " + std::string(fields_[3]) + " outside [0, 1]");
        out.intensity.push_back(static_cast<float>(v[3]));
      }
      if (columns_ == 7) {
        uint16_t c[3];
        for (int k = 0; k < 3; ++k) {
          const double x = v[4 + k];
          if (x < 0 || x > 255 || x != std::floor(x))
            return Fail("colour " + std::string(fields_[size_t(4 + k)]) +
                        " is not an integer 0..255");
          c[k] = static_cast<uint16_t>(x * 257);
        }
        out.color.push_back({c[0], c[1], c[2]});
      }
      ++n;
    }
    return n;
  }

  std::unique_ptr<Source> src_;
  ScanInfo info_;
  std::string line_;
  std::vector<std::string_view> fields_;
  uint64_t line_no_ = 0, skipped_ = 0;
  uint64_t rows_ = 0, cols_ = 0, left_ = 0, index_ = 0;
  size_t scan_ = 0, columns_ = 4;
  bool pending_ = false, failed_ = false;
  double rot_[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  core::Vec3d t_;
};

}  // namespace

core::Result<std::unique_ptr<PointReader>> OpenPtxReader(std::unique_ptr<Source> src) {
  auto r = std::make_unique<PtxReader>(std::move(src));
  PW_TRY(r->Open());
  return std::unique_ptr<PointReader>(std::move(r));
}

}  // namespace pw::io
