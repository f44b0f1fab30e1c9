#include "image/image.h"

#include <dlfcn.h>

#include <array>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "image/oiio_codec.h"

namespace pw::image {

namespace {

// The OpenImageIO module (oiio_codec.cpp), opened on first use. Looked for in $PW_IMAGE_CODEC,
// then next to the executable, in ../lib from it, and where the build put it.
struct Codec {
  PwOiioWriteFn write = nullptr;
  PwOiioReadFn read = nullptr;
  PwOiioFreeFn free = nullptr;
  std::string error;
};

const Codec& LoadCodec() {
  static Codec codec;
  static std::once_flag once;
  std::call_once(once, [] {
    constexpr const char* kName = "libpw_image_oiio.so";
    std::vector<std::string> tried;
    if (const char* e = std::getenv("PW_IMAGE_CODEC"); e && *e) tried.push_back(e);
    std::error_code ec;
    const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec) {
      tried.push_back((exe.parent_path() / kName).string());
      tried.push_back((exe.parent_path().parent_path() / "lib" / kName).string());
    }
#ifdef PW_IMAGE_CODEC_PATH
    tried.push_back(PW_IMAGE_CODEC_PATH);
#endif
    std::string why;
    for (const auto& path : tried) {
      if (!std::filesystem::exists(path, ec)) continue;
      void* h = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (!h) {
        const char* d = dlerror();
        why = path + ": " + (d ? d : "dlopen failed");
        continue;
      }
      codec.write = reinterpret_cast<PwOiioWriteFn>(dlsym(h, "pw_oiio_write"));
      codec.read = reinterpret_cast<PwOiioReadFn>(dlsym(h, "pw_oiio_read"));
      codec.free = reinterpret_cast<PwOiioFreeFn>(dlsym(h, "pw_oiio_free"));
      if (codec.write && codec.read && codec.free) return;
      why = path + ": not a pointwall image module";
      codec = {};
      dlclose(h);
    }
    std::string list;
    for (const auto& t : tried) list += (list.empty() ? "" : ", ") + t;
    codec.error = "image support (" + std::string(kName) + ") could not be loaded" +
                  (why.empty() ? " (looked in " + list + "; set PW_IMAGE_CODEC)" : ": " + why);
  });
  return codec;
}

using Pixels = std::unique_ptr<void, PwOiioFreeFn>;

core::Result<PwOiioPixels> ReadPixels(const std::string& path, bool as_float) {
  const Codec& c = LoadCodec();
  if (!c.read) return core::Fail(path, ": ", c.error);
  std::array<char, 512> err{};
  PwOiioPixels px{};
  if (c.read(path.c_str(), as_float ? 1 : 0, &px, err.data(), err.size()) != 0)
    return core::Fail(path, ": ", err.data());
  return px;
}

// Writes to "<path>.tmp" then renames, so a failed write never leaves a partial file.
core::Status WriteAny(const std::string& path, int w, int h, int ch, bool is_float,
                      const void* data) {
  const Codec& c = LoadCodec();
  if (!c.write) return core::Fail(path, ": ", c.error);
  const std::string tmp = path + ".tmp";
  std::array<char, 512> err{};
  if (c.write(path.c_str(), tmp.c_str(), w, h, ch, is_float ? 1 : 0, data, err.data(),
              err.size()) != 0) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    const std::string ext = std::filesystem::path(path).extension().string();
    return core::Fail(
        path, ": ", err.data(),
        std::string(err.data()).rfind("cannot write", 0) == 0 ? " (" + ext + ")" : std::string());
  }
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
  return WriteAny(path, img.width, img.height, 4, false, img.rgba.data());
}

core::Result<Image> ReadImage(const std::string& path) {
  PW_TRY_ASSIGN(PwOiioPixels px, ReadPixels(path, false));
  const Pixels hold(px.data, LoadCodec().free);
  const auto* buf = static_cast<const uint8_t*>(px.data);
  const int nc = px.channels;
  Image img(px.width, px.height);
  for (size_t i = 0, n = size_t(px.width) * px.height; i < n; ++i) {
    const uint8_t* s = &buf[i * size_t(nc)];
    uint8_t* d = &img.rgba[i * 4];
    if (nc >= 3) {
      d[0] = s[0];
      d[1] = s[1];
      d[2] = s[2];
    } else {
      d[0] = d[1] = d[2] = s[0];
    }
    d[3] = nc == 4 ? s[3] : (nc == 2 ? s[1] : 255);
  }
  return img;
}

core::Status WriteFloat(const std::string& path, const FloatImage& img) {
  if (img.width <= 0 || img.height <= 0 ||
      img.data.size() != size_t(img.width) * img.height * img.channels)
    return core::Fail(path, ": float image has inconsistent size");
  return WriteAny(path, img.width, img.height, img.channels, true, img.data.data());
}

core::Result<FloatImage> ReadFloat(const std::string& path) {
  PW_TRY_ASSIGN(PwOiioPixels px, ReadPixels(path, true));
  const Pixels hold(px.data, LoadCodec().free);
  FloatImage img{px.width, px.height, px.channels, {}};
  const auto* f = static_cast<const float*>(px.data);
  img.data.assign(f, f + size_t(px.width) * px.height * px.channels);
  return img;
}

}  // namespace pw::image
