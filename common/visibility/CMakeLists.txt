# pw::visibility: frustum culling, level of detail, PLP and cPLP, ID-buffer accuracy
# (docs/algorithms.md section 4; docs/architecture-viewer.md). Uses only the hierarchy types of
# octree/model.h, never the model reader.
pw_add_library(visibility
  SOURCES culling.cpp lod.cpp cells.cpp raster.cpp plp.cpp
          culling.h lod.h cells.h raster.h plp.h
  DEPS pw::core pw::image)
