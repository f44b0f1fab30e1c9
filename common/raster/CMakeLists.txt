# The CPU triangle rasteriser (no GL, no third-party library): mesh colouring, hybrid plane
# rendering and Sea of Images share it.
pw_add_library(raster SOURCES raster.cpp raster.h DEPS pw::core)
