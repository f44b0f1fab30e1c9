pw_add_library(core SOURCES progress.cpp camera.cpp result.h vec.h box.h progress.h camera.h
               DEPS Threads::Threads)
