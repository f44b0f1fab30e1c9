find_package(OpenImageIO REQUIRED)
pw_add_library(image SOURCES image.cpp image.h DEPS pw::core PRIVATE_DEPS OpenImageIO::OpenImageIO)
