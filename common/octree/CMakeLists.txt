# pw::octree: the model format (version 3; versions 1-2 still read) (docs/formats/model.md), its reader, builder (oct-gen),
# incremental update (oct-add) and verifier (oct-verify).
pw_add_library(octree
  SOURCES model.h model.cpp format.h format.cpp store.h store.cpp
          input.h input.cpp builder.h build_internal.h build_internal.cpp build.cpp add.cpp
          verify.h verify.cpp stats.h stats.cpp
  DEPS pw::io pw::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json Threads::Threads)
