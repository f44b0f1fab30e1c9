// PCD writer: x y z as doubles, then intensity (float), rgb (PCL's packed 8-bit colour),
// normal_x normal_y normal_z (floats), only those the options ask for. The header needs the point
// count first, so the records are kept in memory until Close().
#include "io/pcd_writer.h"

#include <bit>
#include <charconv>
#include <cstring>

#include "core/format.h"
#include "io/sink.h"

namespace pw::io {
namespace {

class PcdWriter final : public PointWriter {
 public:
  PcdWriter(std::unique_ptr<Sink> sink, const WriterOptions& o)
      : sink_(std::move(sink)),
        attrs_(o.attributes & (kIntensity | kColor | kNormal)),
        ascii_(o.ascii) {}

  core::Status Write(const PointChunk& c) override {
    if (closed_) return core::Fail(sink_->path(), ": write after close");
    for (size_t i = 0; i < c.size(); ++i) {
      const core::Vec3d& p = c.position[i];
      if (!core::IsFinite(p))
        return core::Fail(sink_->path(), ": point ", std::to_string(count_ + i),
                          ": non-finite coordinate");
      Put(p.x);
      Put(p.y);
      Put(p.z);
      if (attrs_ & kIntensity) Put(c.has(kIntensity) ? c.intensity[i] : 0.f);
      if (attrs_ & kColor) {
        const Rgb16 k = c.has(kColor) ? c.color[i] : Rgb16{};
        const uint32_t rgb =
            (uint32_t(k.r >> 8) << 16) | (uint32_t(k.g >> 8) << 8) | uint32_t(k.b >> 8);
        Put(rgb);
      }
      if (attrs_ & kNormal) {
        const core::Vec3f n = c.has(kNormal) ? c.normal[i] : core::Vec3f{};
        Put(n.x);
        Put(n.y);
        Put(n.z);
      }
      if (ascii_) buf_.back() = '\n';
    }
    count_ += c.size();
    return core::Ok();
  }

  core::Status Close() override {
    if (closed_) return core::Fail(sink_->path(), ": closed twice");
    closed_ = true;
    std::string f = "x y z", s = "8 8 8", t = "F F F", n = "1 1 1";
    if (attrs_ & kIntensity) f += " intensity", s += " 4", t += " F", n += " 1";
    if (attrs_ & kColor) f += " rgb", s += " 4", t += " U", n += " 1";
    if (attrs_ & kNormal)
      f += " normal_x normal_y normal_z", s += " 4 4 4", t += " F F F", n += " 1 1 1";
    const std::string cnt = std::to_string(count_);
    const std::string h =
        "# .PCD v0.7 - Point Cloud Data file format (written by pointwall)\n"
        "VERSION 0.7\nFIELDS " +
        f + "\nSIZE " + s + "\nTYPE " + t + "\nCOUNT " + n + "\nWIDTH " + cnt +
        "\nHEIGHT 1\n"
        "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
        cnt + "\nDATA " + (ascii_ ? "ascii" : "binary") + "\n";
    PW_TRY(sink_->Write(h));
    PW_TRY(sink_->Write(buf_.data(), buf_.size()));
    return sink_->Commit();
  }

 private:
  template <class T>
  void Put(T v) {
    if (ascii_) {
      core::AppendNumber(buf_, v);
      buf_ += ' ';
    } else {
      char b[sizeof(T)];
      std::memcpy(b, &v, sizeof(T));  // little-endian host, as PCD binary is
      buf_.append(b, sizeof(T));
    }
  }

  std::unique_ptr<Sink> sink_;
  uint32_t attrs_;
  bool ascii_;
  bool closed_ = false;
  uint64_t count_ = 0;
  std::string buf_;
};

static_assert(std::endian::native == std::endian::little, "writers assume a little-endian host");

}  // namespace

core::Result<std::unique_ptr<PointWriter>> CreatePcdWriter(const std::string& path,
                                                           const WriterOptions& o) {
  PW_TRY_ASSIGN(auto sink, Sink::Create(path));
  return std::unique_ptr<PointWriter>(std::make_unique<PcdWriter>(std::move(sink), o));
}

}  // namespace pw::io
