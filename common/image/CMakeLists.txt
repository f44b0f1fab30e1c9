find_package(OpenImageIO REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
# OpenImageIO is loaded on first use (oiio_codec.cpp as a module, opened by image.cpp), so that
# tools that never touch an image do not pay for loading its ~260 shared libraries at start-up.
add_library(pw_image_oiio MODULE oiio_codec.cpp oiio_codec.h)
target_include_directories(pw_image_oiio PRIVATE ${PROJECT_SOURCE_DIR}/common)
target_link_libraries(pw_image_oiio PRIVATE OpenImageIO::OpenImageIO pw::warnings)
set_target_properties(pw_image_oiio PROPERTIES PREFIX "lib" OUTPUT_NAME pw_image_oiio
                      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
# jpeg.cpp: in-memory JPEG through libturbojpeg (Sea of Images frames and their flat baseline).
pw_add_library(image SOURCES image.cpp image.h oiio_codec.h jpeg.cpp jpeg.h DEPS pw::core
               PRIVATE_DEPS ${CMAKE_DL_LIBS} PkgConfig::TURBOJPEG)
target_compile_definitions(pw_image PRIVATE
  PW_IMAGE_CODEC_PATH="${PROJECT_BINARY_DIR}/lib/libpw_image_oiio.so")
add_dependencies(pw_image pw_image_oiio)
