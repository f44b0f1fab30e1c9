// The small graphics context interface (docs/architecture.md design decision 7). A Context owns one
// OpenGL 4.5 core context and, for windows, the window. Two backends:
//   - "egl":  offscreen, no window system. EGL device platform when a GPU index is asked for
//             (EGL_EXT_platform_device, the way to pick one of several NVIDIA GPUs), otherwise the
//             Mesa surfaceless platform; when the asked platform is unavailable it falls back
//             (device -> surfaceless -> default display) and says so in ContextInfo::notes.
//   - "glfw": a window, windowed or fullscreen on a chosen monitor (needs a DISPLAY; works under
//             xvfb-run).
// Rendering always goes into pw::render's own framebuffer; a window only receives the final
// image (render::Backend::Display), so GL code never knows which backend runs.
//
// This header includes no EGL, GLFW or GL header. GL functions are linked directly (libOpenGL,
// GLVND dispatch): the render module includes <GL/gl.h> with GL_GLEXT_PROTOTYPES.
// A Context is used from one thread at a time: MakeCurrent() on the thread that draws.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/result.h"

namespace pw::gfx {

using ProcAddress = void (*)();

struct ContextOptions {
  std::string backend = "egl";     // "egl" or "glfw"
  int width = 1024, height = 768;  // window size (glfw); nominal size reported by egl
  int gl_major = 4, gl_minor = 5;  // core profile; 4.3 is the minimum for gl-compute
  bool debug = false;              // debug context
  // egl: -1 = surfaceless platform (Mesa); >= 0 = EGL device index (EGL_EXT_platform_device).
  int device = -1;
  // glfw
  std::string title = "pointwall";
  bool fullscreen = false;
  int monitor = 0;      // index into the connected monitors for fullscreen
  bool visible = true;  // false: hidden window (tests)
  bool vsync = false;
  bool set_position = false;  // windowed: place the window at (x, y) screen pixels
  int x = 0, y = 0;
};

// What was actually created, for logs and --json output.
struct ContextInfo {
  std::string backend;   // "egl" or "glfw"
  std::string platform;  // "device 0", "surfaceless", "default display", "x11 window", ...
  std::string gl_vendor, gl_renderer, gl_version;
  std::string notes;  // fallbacks taken, e.g. "EGL device 2 not found (1 device): surfaceless"
};

// Input events from a window (empty for egl). Key codes are GLFW's: printable keys are their
// upper-case ASCII value ('W' = 87, ' ' = 32); the constants below name the others.
struct Event {
  enum class Type : uint8_t { kKey, kMouseButton, kMouseMove, kScroll, kResize, kClose };
  Type type = Type::kKey;
  int key = 0;          // kKey: key code; kMouseButton: button (0 left, 1 right, 2 middle)
  int action = 0;       // 1 press, 0 release, 2 repeat
  int mods = 0;         // 1 shift, 2 control, 4 alt, 8 super
  double x = 0, y = 0;  // kMouseMove: cursor position in pixels; kScroll: offsets; kResize: size
};
inline constexpr int kKeyEscape = 256, kKeyEnter = 257, kKeyTab = 258, kKeyBackspace = 259;
inline constexpr int kKeyRight = 262, kKeyLeft = 263, kKeyDown = 264, kKeyUp = 265;
inline constexpr int kKeyPageUp = 266, kKeyPageDown = 267, kKeyHome = 268, kKeyEnd = 269;
inline constexpr int kKeyF1 = 290;  // F1..F12 = kKeyF1 + 0..11
inline constexpr int kKeyLeftShift = 340, kKeyLeftControl = 341;

class Context {
 public:
  virtual ~Context() = default;
  virtual core::Status MakeCurrent() = 0;
  virtual void ReleaseCurrent() = 0;
  // Drawable size in pixels: the window's framebuffer, or the nominal size for egl.
  virtual int width() const = 0;
  virtual int height() const = 0;
  virtual ProcAddress GetProcAddress(const char* name) const = 0;
  // Shows the default framebuffer (swap buffers); a no-op for offscreen contexts.
  virtual core::Status Present() = 0;
  // Processes window-system events and returns those seen since the last call.
  virtual std::vector<Event> PollEvents() = 0;
  virtual bool ShouldClose() const = 0;
  virtual bool has_window() const = 0;
  virtual const ContextInfo& info() const = 0;
};

// Creates a context and makes it current on the calling thread.
core::Result<std::unique_ptr<Context>> CreateContext(const ContextOptions& options);
core::Result<std::unique_ptr<Context>> CreateEglContext(const ContextOptions& options);
core::Result<std::unique_ptr<Context>> CreateGlfwContext(const ContextOptions& options);

// Number of EGL devices (EGL_EXT_device_enumeration), 0 when enumeration is unavailable.
int CountEglDevices();
// Whether a window system is reachable (DISPLAY or WAYLAND_DISPLAY set): glfw can work.
bool WindowSystemAvailable();

}  // namespace pw::gfx
