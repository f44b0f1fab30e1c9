# Paper 001: RANSAC planes per octree node, textured quads and remaining points, the hybrid layer
# beside a model (docs/tools/planes.md, docs/formats/hybrid.md).

# The layer format itself (reader, writer, codecs) is pw::planes in common/planes.
add_library(pw_prep_planes STATIC
            commands.cpp
            cluster.cpp cluster.h
            ransac.cpp ransac.h
            atlas.cpp atlas.h
            hybrid.cpp hybrid.h)
target_include_directories(pw_prep_planes PUBLIC ${PROJECT_SOURCE_DIR}/preprocess)
target_link_libraries(pw_prep_planes
                      PUBLIC pw::planes pw::core pw::octree pw::image CLI11::CLI11
                      PRIVATE pw::prep_acquisition nlohmann_json::nlohmann_json pw::warnings)
add_library(pw::prep_planes ALIAS pw_prep_planes)
