// libFuzzer target: the camera path parser (docs/formats/camera-path.md).
#include "fuzz_input.h"
#include "viewer/camera_path.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)pw::viewer::ParseCameraPath(pw::fuzz::Text(data, size), "fuzz.path");
  return 0;
}
