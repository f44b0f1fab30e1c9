// rtpi files (docs/formats/rtpi.md): ReadRtpi/WriteRtpi, the streaming reader, the writer that
// turns cartesian points back into strips, RtpiToPoints.
#include <cmath>
#include <numbers>

#include "io/rtpi.h"
#include "io/sink.h"
#include "io/source.h"

namespace pw::io {
namespace {

constexpr char kMagic[8] = {'P', 'W', 'R', 'T', 'P', 'I', '\0', '\0'};
constexpr uint32_t kVersion = 1;
constexpr size_t kFixedHeader = 92;  // up to and including the name length
constexpr size_t kStripHeader = 16;
constexpr size_t kSampleSize = 20;
constexpr uint32_t kMaxName = 65536;
// The writer puts a sample into the current strip when snapping it to the strip's azimuth moves
// it by at most kSnap * (r + |pose translation|), i.e. by about the rounding error of the
// cartesian input itself.
constexpr double kSnap = 1e-12;

double AngleDiff(double a, double b) {
  double d = std::fabs(a - b);
  return std::min(d, std::fabs(d - 2 * std::numbers::pi));
}

struct Header {
  Pose pose;
  uint64_t strips = 0, samples = 0;
  std::string name;
};

// Sequential parser shared by ReadRtpi and the streaming reader.
class Parser {
 public:
  explicit Parser(std::unique_ptr<Source> src) : src_(std::move(src)) {}
  Source& src() { return *src_; }
  const Header& header() const { return h_; }

  core::Status ReadHeader() {
    unsigned char b[kFixedHeader];
    PW_TRY(src_->ReadExact(b, kFixedHeader, "rtpi header"));
    if (std::memcmp(b, kMagic, 8) != 0) return src_->Fail(0, "not an rtpi file (bad magic)");
    uint32_t version = LoadLE<uint32_t>(b + 8), flags = LoadLE<uint32_t>(b + 12);
    if (version != kVersion)
      return src_->Fail(
          8, "unknown rtpi version " + std::to_string(version) + " (this reader knows 1)");
    if (flags != 0) return src_->Fail(12, "unknown flags " + std::to_string(flags));
    double* q[4] = {&h_.pose.qw, &h_.pose.qx, &h_.pose.qy, &h_.pose.qz};
    for (int i = 0; i < 4; ++i) *q[i] = LoadLE<double>(b + 16 + 8 * i);
    h_.pose.t = {LoadLE<double>(b + 48), LoadLE<double>(b + 56), LoadLE<double>(b + 64)};
    double n = std::sqrt(h_.pose.qw * h_.pose.qw + h_.pose.qx * h_.pose.qx +
                         h_.pose.qy * h_.pose.qy + h_.pose.qz * h_.pose.qz);
    if (!std::isfinite(n) || std::fabs(n - 1) > 1e-9 || !core::IsFinite(h_.pose.t))
      return src_->Fail(16, "pose is not a finite unit quaternion and translation");
    h_.strips = LoadLE<uint64_t>(b + 72);
    h_.samples = LoadLE<uint64_t>(b + 80);
    uint32_t name_len = LoadLE<uint32_t>(b + 88);
    if (name_len > kMaxName)
      return src_->Fail(88, "name length " + std::to_string(name_len) + " too large");
    h_.name.resize(name_len);
    PW_TRY(src_->ReadExact(h_.name.data(), name_len, "scan name"));
    uint64_t rest = src_->remaining();
    // The counts must account for every remaining byte exactly.
    bool fits = h_.strips <= rest / kStripHeader && h_.samples <= rest / kSampleSize &&
                h_.strips * kStripHeader + h_.samples * kSampleSize == rest;
    if (!fits) {
      return src_->Fail(72, "header declares " + std::to_string(h_.strips) + " strips and " +
                                std::to_string(h_.samples) + " samples but " +
                                std::to_string(rest) + " bytes follow the header");
    }
    return core::Ok();
  }

  bool AtEnd() const { return strip_ == h_.strips && left_ == 0; }

  // Reads the next strip header; call when the current strip is used up.
  core::Status NextStrip(double& theta, uint64_t& count) {
    unsigned char b[kStripHeader];
    uint64_t at = src_->tell();
    PW_TRY(src_->ReadExact(b, kStripHeader, "strip header"));
    theta = LoadLE<double>(b);
    count = LoadLE<uint64_t>(b + 8);
    if (!std::isfinite(theta))
      return src_->Fail(at, "strip " + std::to_string(strip_) + ": non-finite theta");
    if (count > h_.samples - seen_) {
      return src_->Fail(at, "strip " + std::to_string(strip_) + " declares " +
                                std::to_string(count) +
                                " samples, more than the header's total leaves");
    }
    theta_ = theta;
    left_ = count;
    seen_ += count;
    index_in_strip_ = 0;
    ++strip_;
    if (strip_ == h_.strips && seen_ != h_.samples) {
      return src_->Fail(at, "strip sample counts add up to " + std::to_string(seen_) +
                                ", the header says " + std::to_string(h_.samples));
    }
    return core::Ok();
  }

  // Reads the next sample of the current strip (left_ > 0).
  core::Status NextSample(RtpiSample& s) {
    unsigned char b[kSampleSize];
    uint64_t at = src_->tell();
    PW_TRY(src_->ReadExact(b, kSampleSize, "sample"));
    s.r = LoadLE<double>(b);
    s.phi = LoadLE<double>(b + 8);
    s.intensity = LoadLE<float>(b + 16);
    s.theta = theta_;
    if (!std::isfinite(s.r) || s.r < 0 || !std::isfinite(s.phi) || !std::isfinite(s.intensity)) {
      return src_->Fail(at, "strip " + std::to_string(strip_ - 1) + " sample " +
                                std::to_string(index_in_strip_) +
                                ": r must be finite and >= 0, phi and intensity finite");
    }
    --left_;
    ++index_in_strip_;
    return core::Ok();
  }

  uint64_t strip() const { return strip_; }  // strips started so far
  uint64_t left() const { return left_; }
  uint64_t index_in_strip() const { return index_in_strip_; }

 private:
  std::unique_ptr<Source> src_;
  Header h_;
  uint64_t strip_ = 0, left_ = 0, seen_ = 0, index_in_strip_ = 0;
  double theta_ = 0;
};

class RtpiReader final : public PointReader {
 public:
  explicit RtpiReader(std::unique_ptr<Source> src) : p_(std::move(src)) {}
  core::Status Open() {
    PW_TRY(p_.ReadHeader());
    const Header& h = p_.header();
    info_.path = p_.src().name();
    info_.format = "rtpi";
    info_.format_version = std::to_string(kVersion);
    info_.declared_points = h.samples;
    info_.count_known = true;
    info_.attributes = kIntensity | kRowCol;
    info_.scans.push_back({h.name, h.pose, h.samples});
    return core::Ok();
  }
  const ScanInfo& info() const override { return info_; }
  core::Result<size_t> Read(PointChunk& out, size_t max_points) override {
    out.clear();
    out.attributes = info_.attributes;
    if (failed_) return core::Fail(info_.path, ": reading after an error");
    size_t n = 0;
    RtpiSample s;
    while (n < max_points) {
      if (p_.left() == 0) {
        if (p_.strip() == p_.header().strips) break;
        double theta;
        uint64_t count;
        auto st = p_.NextStrip(theta, count);
        if (!st.ok()) {
          failed_ = true;
          return st.error();
        }
        continue;
      }
      int32_t row = static_cast<int32_t>(p_.index_in_strip());
      auto st = p_.NextSample(s);
      if (!st.ok()) {
        failed_ = true;
        return st.error();
      }
      out.position.push_back(PoseApply(p_.header().pose, RtpiToLocal(s)));
      out.intensity.push_back(s.intensity);
      out.row.push_back(row);
      out.col.push_back(static_cast<int32_t>(p_.strip() - 1));
      ++n;
    }
    return n;
  }

 private:
  Parser p_;
  ScanInfo info_;
  bool failed_ = false;
};

void PutBytes(std::string& s, const void* p, size_t n) { s.append(static_cast<const char*>(p), n); }
template <class T>
void Put(std::string& s, T v) {
  PutBytes(s, &v, sizeof v);
}

std::string HeaderBytes(const Pose& pose, uint64_t strips, uint64_t samples,
                        const std::string& name) {
  std::string h(kMagic, 8);
  Put<uint32_t>(h, kVersion);
  Put<uint32_t>(h, 0);
  for (double v : {pose.qw, pose.qx, pose.qy, pose.qz, pose.t.x, pose.t.y, pose.t.z}) Put(h, v);
  Put<uint64_t>(h, strips);
  Put<uint64_t>(h, samples);
  Put<uint32_t>(h, static_cast<uint32_t>(name.size()));
  h += name;
  return h;
}

core::Status CheckPose(const std::string& path, const Pose& p) {
  double n = std::sqrt(p.qw * p.qw + p.qx * p.qx + p.qy * p.qy + p.qz * p.qz);
  if (!std::isfinite(n) || std::fabs(n - 1) > 1e-9 || !core::IsFinite(p.t))
    return core::Fail(path, ": pose is not a finite unit quaternion and translation");
  return core::Ok();
}

core::Status CheckSample(const std::string& path, const RtpiSample& s, size_t strip, size_t i) {
  if (!std::isfinite(s.r) || s.r < 0 || !std::isfinite(s.phi) || !std::isfinite(s.theta) ||
      !std::isfinite(s.intensity)) {
    return core::Fail(path, ": strip ", std::to_string(strip), " sample ", std::to_string(i),
                      ": r must be finite and >= 0, theta, phi and intensity finite");
  }
  return core::Ok();
}

// Cartesian points -> strips in the pose's frame.
class RtpiWriter final : public PointWriter {
 public:
  RtpiWriter(std::unique_ptr<Sink> sink, const WriterOptions& o)
      : sink_(std::move(sink)), pose_(o.pose), name_(o.scan_name), t_norm_(core::Norm(o.pose.t)) {}
  core::Status Begin() {
    PW_TRY(CheckPose(sink_->path(), pose_));
    if (name_.size() > kMaxName) return core::Fail(sink_->path(), ": scan name too long");
    return sink_->Write(HeaderBytes(pose_, 0, 0, name_));
  }
  core::Status Write(const PointChunk& c) override {
    if (closed_) return core::Fail(sink_->path(), ": write after close");
    bool rc = c.has(kRowCol);
    for (size_t i = 0; i < c.size(); ++i) {
      if (!core::IsFinite(c.position[i])) {
        return core::Fail(sink_->path(), ": point ", std::to_string(count_ + i),
                          ": non-finite coordinate");
      }
      float inten = c.has(kIntensity) ? c.intensity[i] : 0.f;
      RtpiSample s = LocalToRtpi(PoseApplyInverse(pose_, c.position[i]), inten);
      int32_t col = rc ? c.col[i] : 0;
      double h = s.r * std::cos(s.phi);  // distance from the scanner's vertical axis
      bool same = have_strip_ && (!rc || col == strip_col_) &&
                  (s.r == 0 || strip_zero_only_ ||
                   h * AngleDiff(s.theta, strip_theta_) <= kSnap * (s.r + t_norm_));
      if (!same) {
        PW_TRY(FlushStrip());
        have_strip_ = true;
        strip_col_ = col;
        strip_theta_ = s.theta;
        strip_zero_only_ = s.r == 0;
      } else if (strip_zero_only_ && s.r != 0) {
        strip_theta_ = s.theta;
        strip_zero_only_ = false;
      }
      PW_TRY(CheckSample(sink_->path(), s, strips_, strip_buf_.size() / kSampleSize));
      Put(strip_buf_, s.r);
      Put(strip_buf_, s.phi);
      Put(strip_buf_, s.intensity);
    }
    count_ += c.size();
    return core::Ok();
  }
  core::Status Close() override {
    if (closed_) return core::Fail(sink_->path(), ": closed twice");
    closed_ = true;
    PW_TRY(FlushStrip());
    std::string h = HeaderBytes(pose_, strips_, count_, name_);
    PW_TRY(sink_->WriteAt(0, h.data(), h.size()));
    return sink_->Commit();
  }

 private:
  core::Status FlushStrip() {
    if (!have_strip_) return core::Ok();
    std::string sh;
    Put(sh, strip_theta_);
    Put<uint64_t>(sh, strip_buf_.size() / kSampleSize);
    PW_TRY(sink_->Write(sh));
    PW_TRY(sink_->Write(strip_buf_));
    strip_buf_.clear();
    ++strips_;
    have_strip_ = false;
    return core::Ok();
  }

  std::unique_ptr<Sink> sink_;
  Pose pose_;
  std::string name_;
  double t_norm_;
  bool closed_ = false, have_strip_ = false, strip_zero_only_ = false;
  int32_t strip_col_ = 0;
  double strip_theta_ = 0;
  std::string strip_buf_;
  uint64_t strips_ = 0, count_ = 0;
};

}  // namespace

core::Result<std::unique_ptr<PointReader>> OpenRtpiReader(std::unique_ptr<Source> src) {
  auto r = std::make_unique<RtpiReader>(std::move(src));
  PW_TRY(r->Open());
  return std::unique_ptr<PointReader>(std::move(r));
}

core::Result<std::unique_ptr<PointWriter>> CreateRtpiWriter(const std::string& path,
                                                            const WriterOptions& o) {
  PW_TRY_ASSIGN(auto sink, Sink::Create(path));
  auto w = std::make_unique<RtpiWriter>(std::move(sink), o);
  PW_TRY(w->Begin());
  return std::unique_ptr<PointWriter>(std::move(w));
}

core::Result<RtpiScan> ReadRtpi(const std::string& path) {
  PW_TRY_ASSIGN(auto src, Source::OpenFile(path));
  Parser p(std::move(src));
  PW_TRY(p.ReadHeader());
  RtpiScan scan;
  scan.name = p.header().name;
  scan.pose = p.header().pose;
  // Grow as data arrives (the header counts were checked against the file size).
  while (p.strip() < p.header().strips) {
    double theta;
    uint64_t count;
    PW_TRY(p.NextStrip(theta, count));
    RtpiStrip& st = scan.strips.emplace_back();
    st.samples.resize(count);
    for (auto& s : st.samples) PW_TRY(p.NextSample(s));
  }
  return scan;
}

core::Status WriteRtpi(const std::string& path, const RtpiScan& scan) {
  PW_TRY(CheckPose(path, scan.pose));
  if (scan.name.size() > kMaxName) return core::Fail(path, ": scan name too long");
  PW_TRY_ASSIGN(auto sink, Sink::Create(path));
  PW_TRY(sink->Write(HeaderBytes(scan.pose, scan.strips.size(), scan.point_count(), scan.name)));
  std::string buf;
  for (size_t k = 0; k < scan.strips.size(); ++k) {
    const auto& samples = scan.strips[k].samples;
    double theta = samples.empty() ? 0.0 : samples[0].theta;
    buf.clear();
    Put(buf, theta);
    Put<uint64_t>(buf, samples.size());
    for (size_t i = 0; i < samples.size(); ++i) {
      const RtpiSample& s = samples[i];
      PW_TRY(CheckSample(path, s, k, i));
      if (s.theta != theta) {
        return core::Fail(path, ": strip ", std::to_string(k), " sample ", std::to_string(i),
                          ": theta ", FormatDouble(s.theta), " differs from the strip's ",
                          FormatDouble(theta), " (rtpi stores one azimuth per strip)");
      }
      Put(buf, s.r);
      Put(buf, s.phi);
      Put(buf, s.intensity);
    }
    PW_TRY(sink->Write(buf));
  }
  return sink->Commit();
}

PointChunk RtpiToPoints(const RtpiScan& scan) {
  PointChunk c;
  c.attributes = kIntensity | kRowCol;
  c.reserve(scan.point_count());
  for (size_t k = 0; k < scan.strips.size(); ++k) {
    const auto& samples = scan.strips[k].samples;
    for (size_t i = 0; i < samples.size(); ++i) {
      c.position.push_back(PoseApply(scan.pose, RtpiToLocal(samples[i])));
      c.intensity.push_back(samples[i].intensity);
      c.row.push_back(static_cast<int32_t>(i));
      c.col.push_back(static_cast<int32_t>(k));
    }
  }
  return c;
}

}  // namespace pw::io
