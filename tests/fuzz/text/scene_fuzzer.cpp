// libFuzzer target: the scene file parser of the simulated acquisition (docs/formats/scene.md).
// Mesh and texture paths resolve against a folder that does not exist, so the parser's own
// checks are what runs. A scene with a small omnidirectional capture is also planned (path,
// stored poses, fiducial observations) and its proxy tessellated, with the values the parser let
// through.
#include "acquisition/omni_capture.h"
#include "acquisition/scene.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto s =
      pw::prep::sim::ParseScene(pw::fuzz::Text(data, size), "fuzz.toml", "/nonexistent-pw-fuzz");
  if (s.ok() && s->has_omni && s->objects.size() <= 32 &&
      pw::prep::sim::CapturePath(s->omni).size() <= 64) {
    pw::soi::OmniCamera cam = s->omni.camera;
    cam.width = cam.height = 8;  // the camera model is fuzzed by fuzz_soi_capture
    (void)pw::prep::sim::PlanCapture(*s, cam);
    if (s->omni.proxy_segments <= 64) (void)pw::prep::sim::ProxyTriangles(*s, true);
  }
  return 0;
}
