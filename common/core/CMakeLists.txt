pw_add_library(core SOURCES progress.cpp camera.cpp crc32c.cpp file.cpp version.cpp result.h vec.h box.h progress.h
               bytes.h camera.h crc32c.h file.h version.h format.h
               DEPS Threads::Threads)
set_source_files_properties(version.cpp PROPERTIES COMPILE_DEFINITIONS PW_VERSION="${PROJECT_VERSION}")
