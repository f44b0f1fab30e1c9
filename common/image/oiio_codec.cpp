// The OpenImageIO side of pw::image, built as a loadable module (libpw_image_oiio.so) that
// image.cpp opens on the first image call: OpenImageIO pulls in some 260 shared libraries, whose
// loading cost every tool about half a second at start-up, also those that never touch an image.
// A plain C interface (oiio_codec.h), so that nothing of OpenImageIO crosses the boundary.
#include "image/oiio_codec.h"

#include <OpenImageIO/imageio.h>

#include <cstdlib>
#include <cstring>
#include <string>

namespace {

void SetError(char* err, size_t n, const std::string& s) {
  if (!err || n == 0) return;
  std::strncpy(err, s.c_str(), n - 1);
  err[n - 1] = '\0';
}

}  // namespace

extern "C" {

int pw_oiio_write(const char* format_path, const char* path, int width, int height, int channels,
                  int is_float, const void* data, char* err, size_t err_len) {
  const OIIO::TypeDesc type = is_float ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8;
  auto out = OIIO::ImageOutput::create(format_path);
  if (!out) {
    SetError(err, err_len, "cannot write images of this type");
    return 1;
  }
  OIIO::ImageSpec spec(width, height, channels, type);
  // Our pixels are straight (unassociated) alpha, as PNG stores them: written as they are.
  spec.attribute("oiio:UnassociatedAlpha", 1);
  if (!out->open(path, spec) || !out->write_image(type, data)) {
    SetError(err, err_len, out->geterror());
    out->close();
    return 1;
  }
  if (!out->close()) {
    SetError(err, err_len, out->geterror());
    return 1;
  }
  return 0;
}

int pw_oiio_read(const char* path, int as_float, PwOiioPixels* px, char* err, size_t err_len) {
  // Straight alpha, as stored: without this hint OpenImageIO premultiplies colour by alpha on
  // reading, and an RGBA pixel with alpha < 255 would not come back as written.
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  auto in = OIIO::ImageInput::open(path, &config);
  if (!in) {
    SetError(err, err_len, "cannot read image: " + OIIO::geterror());
    return 1;
  }
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) {
    SetError(err, err_len, "image has no pixels");
    return 1;
  }
  const size_t n = size_t(spec.width) * size_t(spec.height) * size_t(spec.nchannels);
  const size_t bytes = n * (as_float ? sizeof(float) : 1);
  void* buf = std::malloc(bytes);
  if (!buf) {
    SetError(err, err_len, "out of memory for " + std::to_string(bytes) + " bytes of pixels");
    return 1;
  }
  if (!in->read_image(0, 0, 0, spec.nchannels,
                      as_float ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8, buf)) {
    SetError(err, err_len, in->geterror());
    std::free(buf);
    return 1;
  }
  px->width = spec.width;
  px->height = spec.height;
  px->channels = spec.nchannels;
  px->data = buf;
  return 0;
}

void pw_oiio_free(void* data) { std::free(data); }

}  // extern "C"
