# pw::soi: Sea of Images (paper 002): omnidirectional cameras and the capture file, the image tree
# and its coding, the SOI file, the cut cache (and its on-demand LRU baseline) and novel-view
# reconstruction. CGAL is included by delaunay.cpp alone, zlib by deflate.cpp alone.
find_package(CGAL REQUIRED)
find_package(ZLIB REQUIRED)
pw_add_library(soi SOURCES omni_camera.h omni_camera.cpp capture.h capture.cpp
               delaunay.h delaunay.cpp tree.h tree.cpp proxy.h proxy.cpp
               deflate.h deflate.cpp coding.h coding.cpp soi_file.h soi_file.cpp
               build.h build.cpp reconstruct.h reconstruct.cpp cut_cache.h cut_cache.cpp
               sources.h sources.cpp
               lru_baseline.h lru_baseline.cpp
               DEPS pw::core pw::image pw::io Threads::Threads
               PRIVATE_DEPS nlohmann_json::nlohmann_json CGAL::CGAL ZLIB::ZLIB)
