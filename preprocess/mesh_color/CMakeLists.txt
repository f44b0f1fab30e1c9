# Paper 003's mesh colouring (mesh-color): depth images with pw::raster, mesh-colours upsampling,
# the colour blending of registration/color_blend.h (linked, shared with colorize), and texture
# generation (OBJ + MTL + PNG) from the coloured samples.
add_library(pw_prep_mesh_color STATIC
            commands.cpp
            views.cpp views.h
            mesh_color.cpp mesh_color.h
            textures.cpp textures.h)
target_include_directories(pw_prep_mesh_color PUBLIC ${PROJECT_SOURCE_DIR}/preprocess)
target_link_libraries(pw_prep_mesh_color
                      PUBLIC pw::core pw::io pw::image pw::raster pw::prep_registration CLI11::CLI11
                      PRIVATE pw::warnings nlohmann_json::nlohmann_json)
add_library(pw::prep_mesh_color ALIAS pw_prep_mesh_color)
