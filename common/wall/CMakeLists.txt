# pw::wall: wall configuration (TOML) and per-tile off-axis frustums (docs/algorithms.md section 6),
# plus the deterministic point renderer used as the stitching reference and the relative hang
# timeout of the wall ranks.
pw_add_library(wall SOURCES geometry.cpp wall_config.cpp point_renderer.cpp hang_timeout.cpp
               geometry.h wall_config.h point_renderer.h hang_timeout.h
               DEPS pw::core pw::image PRIVATE_DEPS PkgConfig::TOMLPP)
