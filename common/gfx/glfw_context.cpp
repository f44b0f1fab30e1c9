// GLFW window backend: windowed or fullscreen on a chosen monitor, OpenGL core context.
// GLFW calls must come from the main thread (a GLFW rule); the GL context itself may be made
// current on another thread.
#include <mutex>
#include <string>
#include <vector>

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include "gfx/context.h"
#include "gfx/gl_info.h"

namespace pw::gfx {
namespace {

std::mutex g_mutex;
int g_windows = 0;  // live windows; GLFW is terminated when the last one closes
std::string g_last_error;

void OnError(int code, const char* what) {
  g_last_error = std::string(what ? what : "?") + " (GLFW error " + std::to_string(code) + ")";
}

class GlfwContext final : public Context {
 public:
  explicit GlfwContext(GLFWwindow* w, ContextInfo info) : window_(w), info_(std::move(info)) {
    glfwSetWindowUserPointer(w, this);
    glfwSetKeyCallback(w, [](GLFWwindow* win, int key, int, int action, int mods) {
      Self(win)->Push({Event::Type::kKey, key, action, mods, 0, 0});
    });
    glfwSetMouseButtonCallback(w, [](GLFWwindow* win, int button, int action, int mods) {
      Self(win)->Push({Event::Type::kMouseButton, button, action, mods, 0, 0});
    });
    glfwSetCursorPosCallback(w, [](GLFWwindow* win, double x, double y) {
      Self(win)->Push({Event::Type::kMouseMove, 0, 0, 0, x, y});
    });
    glfwSetScrollCallback(w, [](GLFWwindow* win, double x, double y) {
      Self(win)->Push({Event::Type::kScroll, 0, 0, 0, x, y});
    });
    glfwSetFramebufferSizeCallback(w, [](GLFWwindow* win, int fw, int fh) {
      Self(win)->Push({Event::Type::kResize, 0, 0, 0, double(fw), double(fh)});
    });
    glfwSetWindowCloseCallback(w, [](GLFWwindow* win) {
      Self(win)->Push({Event::Type::kClose, 0, 0, 0, 0, 0});
    });
  }
  ~GlfwContext() override {
    std::lock_guard<std::mutex> lock(g_mutex);
    glfwDestroyWindow(window_);
    if (--g_windows == 0) glfwTerminate();
  }
  core::Status MakeCurrent() override {
    glfwMakeContextCurrent(window_);
    return core::Ok();
  }
  void ReleaseCurrent() override { glfwMakeContextCurrent(nullptr); }
  int width() const override {
    int w = 0, h = 0;
    glfwGetFramebufferSize(window_, &w, &h);
    return w;
  }
  int height() const override {
    int w = 0, h = 0;
    glfwGetFramebufferSize(window_, &w, &h);
    return h;
  }
  ProcAddress GetProcAddress(const char* name) const override {
    return reinterpret_cast<ProcAddress>(glfwGetProcAddress(name));
  }
  core::Status Present() override {
    glfwSwapBuffers(window_);
    return core::Ok();
  }
  std::vector<Event> PollEvents() override {
    glfwPollEvents();
    std::vector<Event> out;
    out.swap(events_);
    return out;
  }
  bool ShouldClose() const override { return glfwWindowShouldClose(window_) != 0; }
  bool has_window() const override { return true; }
  const ContextInfo& info() const override { return info_; }
  ContextInfo& mutable_info() { return info_; }

 private:
  static GlfwContext* Self(GLFWwindow* w) {
    return static_cast<GlfwContext*>(glfwGetWindowUserPointer(w));
  }
  void Push(const Event& e) {
    if (events_.size() < 4096) events_.push_back(e);  // bounded if nobody polls
  }
  GLFWwindow* window_;
  ContextInfo info_;
  std::vector<Event> events_;
};

}  // namespace

core::Result<std::unique_ptr<Context>> CreateGlfwContext(const ContextOptions& o) {
  if (!WindowSystemAvailable())
    return core::Fail(
        "gfx: glfw: no window system (DISPLAY is not set; run under xvfb-run for a "
        "virtual screen, or use the egl backend)");
  if (!o.fullscreen && (o.width <= 0 || o.height <= 0))
    return core::Fail("gfx: glfw: window size ", std::to_string(o.width), "x",
                      std::to_string(o.height), " is not positive");
  std::unique_lock<std::mutex> lock(g_mutex);
  glfwSetErrorCallback(OnError);
  if (g_windows == 0 && !glfwInit())
    return core::Fail("gfx: glfw: glfwInit failed: ", g_last_error);
  ++g_windows;
  auto undo = [&]() {
    if (--g_windows == 0) glfwTerminate();
  };
  glfwDefaultWindowHints();
  glfwWindowHint(GLFW_CLIENT_API, GLFW_OPENGL_API);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, o.gl_major);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, o.gl_minor);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_OPENGL_DEBUG_CONTEXT, o.debug ? GLFW_TRUE : GLFW_FALSE);
  glfwWindowHint(GLFW_VISIBLE, o.visible ? GLFW_TRUE : GLFW_FALSE);
  glfwWindowHint(GLFW_DEPTH_BITS, 0);  // we render into our own framebuffer
  glfwWindowHint(GLFW_STENCIL_BITS, 0);
  glfwWindowHint(GLFW_SRGB_CAPABLE, GLFW_FALSE);

  ContextInfo info;
  info.backend = "glfw";
  GLFWmonitor* monitor = nullptr;
  int w = o.width, h = o.height;
  if (o.fullscreen) {
    int count = 0;
    GLFWmonitor** monitors = glfwGetMonitors(&count);
    if (count <= 0 || !monitors) {
      undo();
      return core::Fail("gfx: glfw: fullscreen asked for, but no monitor is connected");
    }
    if (o.monitor < 0 || o.monitor >= count) {
      undo();
      return core::Fail("gfx: glfw: monitor ", std::to_string(o.monitor), " asked for, but ",
                        std::to_string(count), " monitor(s) are connected");
    }
    monitor = monitors[o.monitor];
    const GLFWvidmode* mode = glfwGetVideoMode(monitor);
    if (mode) {  // borderless fullscreen at the monitor's current mode
      glfwWindowHint(GLFW_RED_BITS, mode->redBits);
      glfwWindowHint(GLFW_GREEN_BITS, mode->greenBits);
      glfwWindowHint(GLFW_BLUE_BITS, mode->blueBits);
      glfwWindowHint(GLFW_REFRESH_RATE, mode->refreshRate);
      w = mode->width;
      h = mode->height;
    }
    const char* name = glfwGetMonitorName(monitor);
    info.platform =
        "fullscreen on monitor " + std::to_string(o.monitor) + " (" + (name ? name : "?") + ")";
  } else {
    info.platform = "window";
  }
  GLFWwindow* win = glfwCreateWindow(w, h, o.title.c_str(), monitor, nullptr);
  if (!win) {
    std::string e = g_last_error;
    undo();
    return core::Fail("gfx: glfw: cannot create a ", std::to_string(w), "x", std::to_string(h),
                      " window with an OpenGL ", std::to_string(o.gl_major), ".",
                      std::to_string(o.gl_minor), " core context: ", e);
  }
  if (o.set_position && !monitor) glfwSetWindowPos(win, o.x, o.y);
  lock.unlock();
  auto c = std::make_unique<GlfwContext>(win, info);
  PW_TRY(c->MakeCurrent());
  glfwSwapInterval(o.vsync ? 1 : 0);
  detail::FillGlStrings(c->mutable_info());
  PW_TRY(detail::CheckGlVersion(o.gl_major, o.gl_minor, "gfx: glfw"));
  return std::unique_ptr<Context>(std::move(c));
}

}  // namespace pw::gfx
