pw_add_library(core SOURCES progress.cpp camera.cpp crc32c.cpp result.h vec.h box.h progress.h camera.h crc32c.h
               DEPS Threads::Threads)
