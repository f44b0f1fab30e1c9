# pw::viewer: the sequential out-of-core frame renderer (paper 000 section 6): visibility + node
# cache + draw backend, camera paths, and paper 001's hybrid rendering of the layer that
# pw::planes reads (docs/architecture-viewer.md).
pw_add_library(viewer
  SOURCES frame_renderer.cpp camera_path.cpp walk.cpp hybrid.cpp frame_renderer.h camera_path.h
          walk.h hybrid.h
  DEPS pw::core pw::image pw::gfx pw::render
  PRIVATE_DEPS pw::visibility pw::cache pw::octree pw::planes)
