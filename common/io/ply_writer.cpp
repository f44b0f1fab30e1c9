// PLY writer: binary_little_endian (default) or ascii; see docs/formats/ply.md.
#include <bit>
#include <charconv>
#include <cstring>

#include "core/format.h"
#include "io/sink.h"
#include "io/source.h"

namespace pw::io {
namespace {

constexpr int kCountWidth = 20;  // digits reserved for the vertex count

class PlyWriter final : public PointWriter {
 public:
  PlyWriter(std::unique_ptr<Sink> sink, const WriterOptions& o)
      : sink_(std::move(sink)), attrs_(o.attributes), ascii_(o.ascii) {}

  core::Status Begin() {
    std::string h = "ply\n";
    h += ascii_ ? "format ascii 1.0\n" : "format binary_little_endian 1.0\n";
    h += "comment written by pointwall\n";
    count_offset_ = h.size() + std::strlen("element vertex ");
    h += CountLines(0);
    h += "property double x\nproperty double y\nproperty double z\n";
    if (attrs_ & kIntensity) h += "property float intensity\n";
    if (attrs_ & kColor) h += "property ushort red\nproperty ushort green\nproperty ushort blue\n";
    if (attrs_ & kNormal) h += "property float nx\nproperty float ny\nproperty float nz\n";
    if (attrs_ & kRowCol) h += "property int row\nproperty int col\n";
    if (attrs_ & kScanIndex) h += "property ushort scan_index\n";
    h += "end_header\n";
    return sink_->Write(h);
  }

  core::Status Write(const PointChunk& c) override {
    if (closed_) return core::Fail(sink_->path(), ": write after close");
    buf_.clear();
    at_ = 0;
    if (!ascii_) buf_.resize(c.size() * RecordSize());
    for (size_t i = 0; i < c.size(); ++i) {
      const core::Vec3d& p = c.position[i];
      if (!core::IsFinite(p)) {
        return core::Fail(sink_->path(), ": point ", std::to_string(count_ + i),
                          ": non-finite coordinate");
      }
      if (ascii_) {
        Num(p.x);
        Num(p.y);
        Num(p.z);
        if (attrs_ & kIntensity) Num(c.has(kIntensity) ? c.intensity[i] : 0.f);
        if (attrs_ & kColor) {
          Rgb16 k = c.has(kColor) ? c.color[i] : Rgb16{};
          Int(k.r);
          Int(k.g);
          Int(k.b);
        }
        if (attrs_ & kNormal) {
          core::Vec3f n = c.has(kNormal) ? c.normal[i] : core::Vec3f{};
          Num(n.x);
          Num(n.y);
          Num(n.z);
        }
        if (attrs_ & kRowCol) {
          Int(c.has(kRowCol) ? c.row[i] : 0);
          Int(c.has(kRowCol) ? c.col[i] : 0);
        }
        if (attrs_ & kScanIndex) Int(c.has(kScanIndex) ? c.scan[i] : 0);
        buf_.back() = '\n';
      } else {
        Put(p.x);
        Put(p.y);
        Put(p.z);
        if (attrs_ & kIntensity) Put(c.has(kIntensity) ? c.intensity[i] : 0.f);
        if (attrs_ & kColor) {
          Rgb16 k = c.has(kColor) ? c.color[i] : Rgb16{};
          Put(k.r);
          Put(k.g);
          Put(k.b);
        }
        if (attrs_ & kNormal) {
          core::Vec3f n = c.has(kNormal) ? c.normal[i] : core::Vec3f{};
          Put(n.x);
          Put(n.y);
          Put(n.z);
        }
        if (attrs_ & kRowCol) {
          Put(c.has(kRowCol) ? c.row[i] : 0);
          Put(c.has(kRowCol) ? c.col[i] : 0);
        }
        if (attrs_ & kScanIndex) Put(static_cast<uint16_t>(c.has(kScanIndex) ? c.scan[i] : 0));
      }
    }
    PW_TRY(sink_->Write(buf_.data(), buf_.size()));
    count_ += c.size();
    return core::Ok();
  }

  core::Status Close() override {
    if (closed_) return core::Fail(sink_->path(), ": closed twice");
    closed_ = true;
    std::string lines = CountLines(count_);
    PW_TRY(
        sink_->WriteAt(count_offset_ - std::strlen("element vertex "), lines.data(), lines.size()));
    return sink_->Commit();
  }

 private:
  // "element vertex N\ncomment <padding>\n" with a constant total length.
  static std::string CountLines(uint64_t n) {
    std::string d = std::to_string(n);
    return "element vertex " + d + "\ncomment " + std::string(kCountWidth - d.size(), '-') + "\n";
  }
  template <class T>
  void Put(T v) {
    // The build targets little-endian machines; Write() sized buf_ for the whole chunk.
    std::memcpy(buf_.data() + at_, &v, sizeof(T));
    at_ += sizeof(T);
  }
  template <class T>
  void Num(T v) {
    core::AppendNumber(buf_, v);
    buf_ += ' ';
  }
  size_t RecordSize() const {
    size_t n = 24;
    if (attrs_ & kIntensity) n += 4;
    if (attrs_ & kColor) n += 6;
    if (attrs_ & kNormal) n += 12;
    if (attrs_ & kRowCol) n += 8;
    if (attrs_ & kScanIndex) n += 2;
    return n;
  }
  void Int(int64_t v) {
    buf_ += std::to_string(v);
    buf_ += ' ';
  }

  std::unique_ptr<Sink> sink_;
  uint32_t attrs_;
  bool ascii_;
  bool closed_ = false;
  uint64_t count_ = 0;
  size_t count_offset_ = 0;
  std::string buf_;
  size_t at_ = 0;
};

static_assert(std::endian::native == std::endian::little, "writers assume a little-endian host");

}  // namespace

core::Result<std::unique_ptr<PointWriter>> CreatePlyWriter(const std::string& path,
                                                           const WriterOptions& o) {
  PW_TRY_ASSIGN(auto sink, Sink::Create(path));
  auto w = std::make_unique<PlyWriter>(std::move(sink), o);
  PW_TRY(w->Begin());
  return std::unique_ptr<PointWriter>(std::move(w));
}

}  // namespace pw::io
