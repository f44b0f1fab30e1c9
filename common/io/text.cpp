// PTS (Leica) and XYZ text readers and the XYZ writer: docs/formats/text.md.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>

#include "core/format.h"
#include "io/sink.h"
#include "io/source.h"

namespace pw::io {
namespace {

enum Col { kCx, kCy, kCz, kCi, kCr, kCg, kCb, kCnx, kCny, kCnz, kCignore };

// Shared line handling for PTS and XYZ.
class TextReader : public PointReader {
 public:
  TextReader(std::unique_ptr<Source> src, bool pts) : src_(std::move(src)), pts_(pts) {}

  const ScanInfo& info() const override { return info_; }

  core::Result<size_t> Read(PointChunk& out, size_t max_points) override {
    out.clear();
    out.attributes = info_.attributes;
    if (failed_) return core::Fail(src_->name(), ": reading after an error");
    auto r = ReadImpl(out, max_points);
    if (!r.ok()) failed_ = true;
    return r;
  }

  core::Status Open() {
    info_.path = src_->name();
    info_.format = pts_ ? "pts" : "xyz";
    // Find the first data line (and, for PTS, the count line before it) to fix the columns.
    if (pts_) {
      PW_TRY_ASSIGN(bool got, NextContentLine());
      if (!got)
        return core::Fail(src_->name(), ": line ", std::to_string(line_no_),
                          ": empty PTS file (no point count)");
      PW_TRY(ParseCountLine());
      info_.declared_points = block_left_;
    }
    PW_TRY_ASSIGN(bool got, NextContentLine());
    have_line_ = got;
    if (!got) {
      if (pts_ && block_left_ > 0) return TooFew();
      cols_ = {kCx, kCy, kCz};
      info_.attributes = 0;
      return core::Ok();
    }
    if (!pts_ && !LooksNumeric()) {
      // A header line naming the columns.
      for (auto t : fields_) {
        std::string n(t);
        std::transform(n.begin(), n.end(), n.begin(),
                       [](unsigned char c) { return std::tolower(c); });
        while (!n.empty() && (n[0] == '/' || n[0] == '#')) n.erase(0, 1);
        Col c = kCignore;
        if (n == "x")
          c = kCx;
        else if (n == "y")
          c = kCy;
        else if (n == "z")
          c = kCz;
        else if (n == "i" || n == "intensity" || n == "reflectance" || n == "scalar_intensity")
          c = kCi;
        else if (n == "r" || n == "red")
          c = kCr;
        else if (n == "g" || n == "green")
          c = kCg;
        else if (n == "b" || n == "blue")
          c = kCb;
        else if (n == "nx" || n == "normal_x")
          c = kCnx;
        else if (n == "ny" || n == "normal_y")
          c = kCny;
        else if (n == "nz" || n == "normal_z")
          c = kCnz;
        cols_.push_back(c);
      }
      PW_TRY_ASSIGN(bool more, NextContentLine());
      have_line_ = more;
    } else {
      switch (fields_.size()) {
        case 3:
          cols_ = {kCx, kCy, kCz};
          break;
        case 4:
          cols_ = {kCx, kCy, kCz, kCi};
          break;
        case 6:
          cols_ = {kCx, kCy, kCz, kCr, kCg, kCb};
          break;
        case 7:
          cols_ = {kCx, kCy, kCz, kCi, kCr, kCg, kCb};
          break;
        default:
          return core::Fail(src_->name(), ": line ", std::to_string(line_no_), ": ",
                            std::to_string(fields_.size()),
                            " columns; expected x y z [intensity] [r g b] (3, 4, 6 or 7 columns)");
      }
    }
    bool has[kCignore + 1] = {};
    for (Col c : cols_) {
      if (c != kCignore && has[c])
        return core::Fail(src_->name(), ": line ", std::to_string(line_no_),
                          ": a column is named twice");
      has[c] = true;
    }
    if (!has[kCx] || !has[kCy] || !has[kCz])
      return core::Fail(src_->name(), ": line ", std::to_string(line_no_),
                        ": no x, y and z columns");
    uint32_t a = 0;
    if (has[kCi]) a |= kIntensity;
    if (has[kCr] && has[kCg] && has[kCb]) a |= kColor;
    if (has[kCnx] && has[kCny] && has[kCnz]) a |= kNormal;
    info_.attributes = a;
    return core::Ok();
  }

 private:
  // Next line that is not blank or a comment; its fields are in fields_.
  core::Result<bool> NextContentLine() {
    while (true) {
      PW_TRY_ASSIGN(bool got, src_->ReadLine(line_));
      if (!got) return false;
      ++line_no_;
      std::string_view v(line_);
      size_t i = v.find_first_not_of(" \t");
      if (i == std::string_view::npos) continue;
      if (v[i] == '#') continue;
      if (v.substr(i, 2) == "//") {
        // A comment, except that the first line may name the columns ("//X,Y,Z,R,G,B").
        bool header = header_allowed_ && !pts_ && i + 2 < v.size() &&
                      std::isalpha(static_cast<unsigned char>(v[i + 2]));
        if (!header) continue;
      }
      header_allowed_ = false;
      SplitFields(v, fields_, !pts_);
      return true;
    }
  }

  bool LooksNumeric() const {
    double d;
    for (auto t : fields_)
      if (!ParseNumber(t, d)) return false;
    return true;
  }

  core::Status ParseCountLine() {
    double d;
    if (fields_.size() != 1 || !ParseNumber(fields_[0], d) || d < 0 || d != std::floor(d) ||
        d > 1e15) {
      return core::Fail(src_->name(), ": line ", std::to_string(line_no_),
                        ": expected the point count of a PTS block, got \"", line_.substr(0, 80),
                        "\"");
    }
    block_left_ = static_cast<uint64_t>(d);
    block_count_ = block_left_;
    return core::Ok();
  }

  core::Error TooFew() const {
    return core::Fail(src_->name(), ": line ", std::to_string(line_no_), ": file ends after ",
                      std::to_string(block_count_ - block_left_), " of ",
                      std::to_string(block_count_), " points declared by the block's count line");
  }

  core::Error LineFail(const std::string& what) const {
    return core::Fail(src_->name(), ": line ", std::to_string(line_no_), ": point ",
                      std::to_string(done_), ": ", what);
  }

  core::Result<size_t> ReadImpl(PointChunk& out, size_t max_points) {
    size_t n = 0;
    double v[kCignore + 1];
    while (n < max_points) {
      if (!have_line_) {
        if (pts_ && block_left_ > 0) return TooFew();
        break;
      }
      if (pts_ && block_left_ == 0) {
        // Another block of a multi-scan PTS file must start with its count line.
        if (fields_.size() != 1) {
          return core::Fail(src_->name(), ": line ", std::to_string(line_no_),
                            ": more points than the block's count line declared (",
                            std::to_string(block_count_), ")");
        }
        PW_TRY(ParseCountLine());
        PW_TRY_ASSIGN(bool got, NextContentLine());
        have_line_ = got;
        continue;
      }
      if (fields_.size() != cols_.size()) {
        return LineFail(std::to_string(fields_.size()) + " columns, the first line had " +
                        std::to_string(cols_.size()));
      }
      for (size_t k = 0; k < cols_.size(); ++k) {
        double d;
        if (!ParseNumber(fields_[k], d)) {
          std::string what(1, '"');
          what.append(fields_[k]).append("\" is not a number");
          return LineFail(what);
        }
        v[cols_[k]] = d;
      }
      core::Vec3d p{v[kCx], v[kCy], v[kCz]};
      if (!core::IsFinite(p)) return LineFail("non-finite coordinate");
      out.position.push_back(p);
      uint32_t a = info_.attributes;
      if (a & kIntensity) {
        double i = v[kCi];
        if (pts_) {
          if (!(i >= -2048 && i <= 2047))
            return LineFail("intensity " + FormatDouble(i) + " outside Leica's -2048..2047");
          i = (i + 2048) / 4095;
        }
        out.intensity.push_back(static_cast<float>(i));
      }
      if (a & kColor) {
        Rgb16 c;
        uint16_t* dst[3] = {&c.r, &c.g, &c.b};
        for (int k = 0; k < 3; ++k) {
          double x = v[kCr + k];
          if (!(x >= 0 && x <= 255 && x == std::floor(x)))
            return LineFail("colour value " + FormatDouble(x) + " is not an integer in 0..255");
          *dst[k] = static_cast<uint16_t>(x * 257);
        }
        out.color.push_back(c);
      }
      if (a & kNormal) {
        out.normal.push_back({static_cast<float>(v[kCnx]), static_cast<float>(v[kCny]),
                              static_cast<float>(v[kCnz])});
      }
      ++n;
      ++done_;
      if (pts_) --block_left_;
      PW_TRY_ASSIGN(bool got, NextContentLine());
      have_line_ = got;
    }
    return n;
  }

  std::unique_ptr<Source> src_;
  bool pts_;
  ScanInfo info_;
  std::string line_;
  std::vector<std::string_view> fields_;
  std::vector<Col> cols_;
  uint64_t line_no_ = 0, done_ = 0, block_left_ = 0, block_count_ = 0;
  bool have_line_ = false, failed_ = false, header_allowed_ = true;
};

class XyzWriter final : public PointWriter {
 public:
  XyzWriter(std::unique_ptr<Sink> sink, const WriterOptions& o)
      : sink_(std::move(sink)), attrs_(o.attributes & (kIntensity | kColor)) {}
  core::Status Write(const PointChunk& c) override {
    if (closed_) return core::Fail(sink_->path(), ": write after close");
    buf_.clear();
    auto num = [&](double v) { core::AppendNumber(buf_, v); };
    for (size_t i = 0; i < c.size(); ++i) {
      const core::Vec3d& p = c.position[i];
      if (!core::IsFinite(p))
        return core::Fail(sink_->path(), ": point ", std::to_string(count_ + i),
                          ": non-finite coordinate");
      num(p.x);
      buf_ += ' ';
      num(p.y);
      buf_ += ' ';
      num(p.z);
      if (attrs_ & kIntensity) {
        buf_ += ' ';
        core::AppendNumber(buf_, c.has(kIntensity) ? c.intensity[i] : 0.f);
      }
      if (attrs_ & kColor) {
        Rgb16 k = c.has(kColor) ? c.color[i] : Rgb16{};
        for (uint16_t x : {k.r, k.g, k.b}) {
          buf_ += ' ';
          buf_ += std::to_string((x + 128) / 257);
        }
      }
      buf_ += '\n';
    }
    count_ += c.size();
    return sink_->Write(buf_);
  }
  core::Status Close() override {
    if (closed_) return core::Fail(sink_->path(), ": closed twice");
    closed_ = true;
    return sink_->Commit();
  }

 private:
  std::unique_ptr<Sink> sink_;
  uint32_t attrs_;
  bool closed_ = false;
  uint64_t count_ = 0;
  std::string buf_;
};

core::Result<std::unique_ptr<PointReader>> OpenText(std::unique_ptr<Source> src, bool pts) {
  auto r = std::make_unique<TextReader>(std::move(src), pts);
  PW_TRY(r->Open());
  return std::unique_ptr<PointReader>(std::move(r));
}

}  // namespace

core::Result<std::unique_ptr<PointReader>> OpenPtsReader(std::unique_ptr<Source> src) {
  return OpenText(std::move(src), true);
}
core::Result<std::unique_ptr<PointReader>> OpenXyzReader(std::unique_ptr<Source> src) {
  return OpenText(std::move(src), false);
}

core::Result<std::unique_ptr<PointWriter>> CreateXyzWriter(const std::string& path,
                                                           const WriterOptions& o) {
  PW_TRY_ASSIGN(auto sink, Sink::Create(path));
  return std::unique_ptr<PointWriter>(std::make_unique<XyzWriter>(std::move(sink), o));
}

}  // namespace pw::io
