// EGL offscreen backend: device platform (GPU by index) or Mesa surfaceless, no surface at all
// (EGL_KHR_surfaceless_context); rendering goes into framebuffer objects.
#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstring>
#include <string>
#include <vector>

#include "gfx/context.h"
#include "gfx/gl_info.h"

namespace pw::gfx {
namespace {

std::string EglErrorName(EGLint e) {
  switch (e) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
      return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE:
      return "EGL_BAD_SURFACE";
    default:
      return "EGL error " + std::to_string(e);
  }
}

bool HasExtension(const char* list, const char* name) {
  if (!list) return false;
  size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += n) {
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  }
  return false;
}

const char* ClientExtensions() { return eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS); }

std::vector<EGLDeviceEXT> QueryDevices() {
  std::vector<EGLDeviceEXT> out;
  if (!HasExtension(ClientExtensions(), "EGL_EXT_device_enumeration") &&
      !HasExtension(ClientExtensions(), "EGL_EXT_device_base"))
    return out;
  auto query = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  if (!query) return out;
  EGLint n = 0;
  if (!query(0, nullptr, &n) || n <= 0) return out;
  out.resize(size_t(n));
  if (!query(n, out.data(), &n)) return {};
  out.resize(size_t(n));
  return out;
}

class EglContext final : public Context {
 public:
  EglContext(EGLDisplay d, EGLContext c, int w, int h, ContextInfo info)
      : display_(d), context_(c), width_(w), height_(h), info_(std::move(info)) {}
  ~EglContext() override {
    if (eglGetCurrentContext() == context_)
      eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
    // The display is shared by every context of the process on this platform: not terminated.
  }
  core::Status MakeCurrent() override {
    if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_))
      return core::Fail("gfx: egl: eglMakeCurrent failed: ", EglErrorName(eglGetError()));
    return core::Ok();
  }
  void ReleaseCurrent() override {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }
  int width() const override { return width_; }
  int height() const override { return height_; }
  ProcAddress GetProcAddress(const char* name) const override {
    return reinterpret_cast<ProcAddress>(eglGetProcAddress(name));
  }
  core::Status Present() override { return core::Ok(); }
  std::vector<Event> PollEvents() override { return {}; }
  bool ShouldClose() const override { return false; }
  bool has_window() const override { return false; }
  const ContextInfo& info() const override { return info_; }
  ContextInfo& mutable_info() { return info_; }

 private:
  EGLDisplay display_;
  EGLContext context_;
  int width_, height_;
  ContextInfo info_;
};

// Opens and initialises a display on the platform asked for, falling back as documented.
EGLDisplay OpenDisplay(int device, ContextInfo& info, std::string& why_not) {
  const char* ext = ClientExtensions();
  auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  auto try_init = [&](EGLDisplay d, const std::string& name) -> EGLDisplay {
    if (d == EGL_NO_DISPLAY) {
      why_not += (why_not.empty() ? "" : "; ") + name + ": no display";
      return EGL_NO_DISPLAY;
    }
    EGLint ma = 0, mi = 0;
    if (!eglInitialize(d, &ma, &mi)) {
      why_not += (why_not.empty() ? "" : "; ") + name + ": eglInitialize failed (" +
                 EglErrorName(eglGetError()) + ")";
      return EGL_NO_DISPLAY;
    }
    info.platform = name;
    return d;
  };
  if (device >= 0) {
    std::vector<EGLDeviceEXT> devices = QueryDevices();
    if (!get_platform_display || !HasExtension(ext, "EGL_EXT_platform_device")) {
      why_not = "EGL device " + std::to_string(device) +
                " asked for, but EGL_EXT_platform_device is "
                "unavailable";
    } else if (size_t(device) >= devices.size()) {
      why_not = "EGL device " + std::to_string(device) + " asked for, but " +
                std::to_string(devices.size()) + " device(s) exist";
    } else {
      EGLDisplay d =
          get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[size_t(device)], nullptr);
      if (EGLDisplay ok = try_init(d, "device " + std::to_string(device)); ok != EGL_NO_DISPLAY)
        return ok;
    }
  }
  if (get_platform_display && HasExtension(ext, "EGL_MESA_platform_surfaceless")) {
    EGLDisplay d =
        get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (EGLDisplay ok = try_init(d, "surfaceless"); ok != EGL_NO_DISPLAY) return ok;
  } else {
    why_not +=
        std::string(why_not.empty() ? "" : "; ") + "EGL_MESA_platform_surfaceless unavailable";
  }
  // NVIDIA without the Mesa platform: the first device is the usual headless path.
  if (device < 0 && get_platform_display && HasExtension(ext, "EGL_EXT_platform_device")) {
    std::vector<EGLDeviceEXT> devices = QueryDevices();
    if (!devices.empty()) {
      EGLDisplay d = get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[0], nullptr);
      if (EGLDisplay ok = try_init(d, "device 0"); ok != EGL_NO_DISPLAY) return ok;
    }
  }
  return try_init(eglGetDisplay(EGL_DEFAULT_DISPLAY), "default display");
}

}  // namespace

int CountEglDevices() { return int(QueryDevices().size()); }

core::Result<std::unique_ptr<Context>> CreateEglContext(const ContextOptions& o) {
  if (o.width <= 0 || o.height <= 0)
    return core::Fail("gfx: egl: size ", std::to_string(o.width), "x", std::to_string(o.height),
                      " is not positive");
  ContextInfo info;
  info.backend = "egl";
  std::string why_not;
  EGLDisplay display = OpenDisplay(o.device, info, why_not);
  if (display == EGL_NO_DISPLAY)
    return core::Fail("gfx: egl: no display could be opened (", why_not, ")");
  if (!why_not.empty()) info.notes = why_not + "; using " + info.platform;

  if (!eglBindAPI(EGL_OPENGL_API))
    return core::Fail("gfx: egl: ", info.platform, ": desktop OpenGL is not supported (",
                      EglErrorName(eglGetError()), ")");
  const char* dext = eglQueryString(display, EGL_EXTENSIONS);
  if (!HasExtension(dext, "EGL_KHR_surfaceless_context"))
    return core::Fail("gfx: egl: ", info.platform, ": EGL_KHR_surfaceless_context is unavailable");

  EGLConfig config = nullptr;  // EGL_NO_CONFIG_KHR
  if (!HasExtension(dext, "EGL_KHR_no_config_context")) {
    const EGLint attrs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLint n = 0;
    if (!eglChooseConfig(display, attrs, &config, 1, &n) || n < 1)
      return core::Fail("gfx: egl: ", info.platform, ": no OpenGL-renderable config");
  }
  std::vector<EGLint> cattrs = {
      EGL_CONTEXT_MAJOR_VERSION,       o.gl_major,
      EGL_CONTEXT_MINOR_VERSION,       o.gl_minor,
      EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT};
  if (o.debug) cattrs.insert(cattrs.end(), {EGL_CONTEXT_OPENGL_DEBUG, EGL_TRUE});
  cattrs.push_back(EGL_NONE);
  EGLContext ctx = eglCreateContext(display, config, EGL_NO_CONTEXT, cattrs.data());
  if (ctx == EGL_NO_CONTEXT)
    return core::Fail("gfx: egl: ", info.platform, ": cannot create an OpenGL ",
                      std::to_string(o.gl_major), ".", std::to_string(o.gl_minor),
                      " core context (", EglErrorName(eglGetError()), ")");
  auto c = std::make_unique<EglContext>(display, ctx, o.width, o.height, info);
  PW_TRY(c->MakeCurrent());
  detail::FillGlStrings(c->mutable_info());
  PW_TRY(detail::CheckGlVersion(o.gl_major, o.gl_minor, "gfx: egl"));
  return std::unique_ptr<Context>(std::move(c));
}

}  // namespace pw::gfx
