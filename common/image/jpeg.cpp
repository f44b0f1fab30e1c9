#include "image/jpeg.h"

#include <turbojpeg.h>

#include <memory>

namespace pw::image {
namespace {

struct Handle {
  tjhandle h = nullptr;
  ~Handle() {
    if (h) tjDestroy(h);
  }
};

std::string Why(tjhandle h) { return h ? tjGetErrorStr2(h) : "cannot start the codec"; }

}  // namespace

core::Result<std::vector<uint8_t>> EncodeJpeg(const Pixels8& img, const JpegOptions& options) {
  if (img.width <= 0 || img.height <= 0) return core::Fail("JPEG: empty image");
  if (img.channels != 1 && img.channels != 3)
    return core::Fail("JPEG: ", std::to_string(img.channels), " channels (expected 1 or 3)");
  if (img.data.size() != size_t(img.width) * size_t(img.height) * size_t(img.channels))
    return core::Fail("JPEG: pixel buffer does not match the image size");
  if (options.quality < 1 || options.quality > 100)
    return core::Fail("JPEG: quality ", std::to_string(options.quality), " is outside 1..100");
  Handle c;
  c.h = tjInitCompress();
  if (!c.h) return core::Fail("JPEG: ", Why(nullptr));
  const int pf = img.channels == 1 ? TJPF_GRAY : TJPF_RGB;
  const int ss = img.channels == 1 ? TJSAMP_GRAY : (options.subsample ? TJSAMP_420 : TJSAMP_444);
  unsigned char* out = nullptr;
  unsigned long out_size = 0;
  const int rc = tjCompress2(c.h, img.data.data(), img.width, 0, img.height, pf, &out, &out_size,
                             ss, options.quality, TJFLAG_ACCURATEDCT);
  std::unique_ptr<unsigned char, void (*)(unsigned char*)> owned(out, tjFree);
  if (rc != 0) return core::Fail("JPEG: encode failed: ", Why(c.h));
  return std::vector<uint8_t>(out, out + out_size);
}

core::Result<Pixels8> DecodeJpeg(const uint8_t* data, size_t size, int channels,
                                 const std::string& name, uint64_t max_pixels) {
  if (channels != 1 && channels != 3)
    return core::Fail(name, ": ", std::to_string(channels), " channels requested (1 or 3)");
  if (size == 0 || size > 0xffffffffull) return core::Fail(name, ": corrupt JPEG: bad size");
  Handle d;
  d.h = tjInitDecompress();
  if (!d.h) return core::Fail(name, ": ", Why(nullptr));
  int w = 0, h = 0, ss = 0, cs = 0;
  if (tjDecompressHeader3(d.h, data, static_cast<unsigned long>(size), &w, &h, &ss, &cs) != 0)
    return core::Fail(name, ": corrupt JPEG: ", Why(d.h));
  if (w <= 0 || h <= 0 || uint64_t(w) * uint64_t(h) > max_pixels)
    return core::Fail(name, ": JPEG size ", std::to_string(w), "x", std::to_string(h),
                      " is out of range");
  Pixels8 img;
  img.width = w;
  img.height = h;
  img.channels = channels;
  img.data.resize(size_t(w) * size_t(h) * size_t(channels));
  const int pf = channels == 1 ? TJPF_GRAY : TJPF_RGB;
  if (tjDecompress2(d.h, data, static_cast<unsigned long>(size), img.data.data(), w, 0, h, pf,
                    TJFLAG_ACCURATEDCT | TJFLAG_STOPONWARNING) != 0)
    return core::Fail(name, ": corrupt JPEG: ", Why(d.h));
  return img;
}

}  // namespace pw::image
