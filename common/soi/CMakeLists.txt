# pw::soi: Sea of Images (paper 002): omnidirectional cameras and the capture file, the image tree
# and its coding, the cut cache and novel-view reconstruction.
pw_add_library(soi SOURCES omni_camera.h omni_camera.cpp capture.h capture.cpp
               DEPS pw::core PRIVATE_DEPS nlohmann_json::nlohmann_json)
