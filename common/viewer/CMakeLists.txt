# pw::viewer: the sequential out-of-core frame renderer (paper 000 section 6): visibility + node
# cache + draw backend, and camera paths (docs/architecture-viewer.md).
pw_add_library(viewer
  SOURCES frame_renderer.cpp camera_path.cpp walk.cpp frame_renderer.h camera_path.h walk.h
  DEPS pw::core pw::image pw::gfx
  PRIVATE_DEPS pw::visibility pw::cache pw::octree pw::render)
