// libFuzzer target: the camera intrinsics and pose files (JSON, docs/tools/colorize.md).
#include "fuzz_input.h"
#include "registration/camera_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string path = pw::fuzz::AsFile(data, size, ".json");
  (void)pw::reg::ReadIntrinsics(path);
  (void)pw::reg::ReadCameraPose(path);
  return 0;
}
