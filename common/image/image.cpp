#include "image/image.h"

#include <OpenImageIO/imageio.h>

#include <filesystem>

namespace pw::image {

namespace {

// Writes to "<path>.tmp" then renames, so a failed write never leaves a partial file.
core::Status WriteAny(const std::string& path, int w, int h, int ch, OIIO::TypeDesc type,
                      const void* data) {
  std::string tmp = path + ".tmp";
  std::string ext = std::filesystem::path(path).extension().string();
  auto out = OIIO::ImageOutput::create(path);
  if (!out) return core::Fail(path, ": cannot write images of this type (", ext, ")");
  OIIO::ImageSpec spec(w, h, ch, type);
  if (!out->open(tmp, spec)) return core::Fail(path, ": ", out->geterror());
  if (!out->write_image(type, data)) {
    std::string e = out->geterror();
    out->close();
    std::filesystem::remove(tmp);
    return core::Fail(path, ": ", e);
  }
  if (!out->close()) return core::Fail(path, ": ", out->geterror());
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return core::Fail(path, ": rename failed: ", ec.message());
  return core::Ok();
}

}  // namespace

core::Status WritePng(const std::string& path, const Image& img) {
  if (img.width <= 0 || img.height <= 0 || img.rgba.size() != size_t(img.width) * img.height * 4)
    return core::Fail(path, ": image has inconsistent size ", std::to_string(img.width), "x",
                      std::to_string(img.height));
  return WriteAny(path, img.width, img.height, 4, OIIO::TypeDesc::UINT8, img.rgba.data());
}

core::Result<Image> ReadImage(const std::string& path) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) return core::Fail(path, ": cannot read image: ", OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0)
    return core::Fail(path, ": image has no pixels");
  std::vector<uint8_t> buf(size_t(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, buf.data()))
    return core::Fail(path, ": ", in->geterror());
  Image img(spec.width, spec.height);
  for (size_t i = 0, n = size_t(spec.width) * spec.height; i < n; ++i) {
    const uint8_t* s = &buf[i * spec.nchannels];
    uint8_t* d = &img.rgba[i * 4];
    if (spec.nchannels >= 3) {
      d[0] = s[0]; d[1] = s[1]; d[2] = s[2];
    } else {
      d[0] = d[1] = d[2] = s[0];
    }
    d[3] = spec.nchannels == 4 ? s[3] : (spec.nchannels == 2 ? s[1] : 255);
  }
  return img;
}

core::Status WriteFloat(const std::string& path, const FloatImage& img) {
  if (img.width <= 0 || img.height <= 0 ||
      img.data.size() != size_t(img.width) * img.height * img.channels)
    return core::Fail(path, ": float image has inconsistent size");
  return WriteAny(path, img.width, img.height, img.channels, OIIO::TypeDesc::FLOAT,
                  img.data.data());
}

core::Result<FloatImage> ReadFloat(const std::string& path) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) return core::Fail(path, ": cannot read image: ", OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  FloatImage img{spec.width, spec.height, spec.nchannels, {}};
  img.data.resize(size_t(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, img.data.data()))
    return core::Fail(path, ": ", in->geterror());
  return img;
}

}  // namespace pw::image
