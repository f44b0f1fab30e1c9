// Uses the installed library from outside the project: writes a grid of points to a PLY file,
// builds an octree model from it, opens the model and prints what it holds, and projects a
// direction through an omnidirectional camera (checked by tests/install/install_test.sh).
#include <cstdio>
#include <string>

#include "core/version.h"
#include "io/reader.h"
#include "io/writer.h"
#include "octree/builder.h"
#include "octree/input.h"
#include "octree/model.h"
#include "soi/omni_camera.h"
#include "viewer/camera_path.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  const std::string ply = dir + "/grid.ply";
  pw::io::PointChunk chunk;
  for (int i = 0; i < 50; ++i)
    for (int j = 0; j < 40; ++j) chunk.position.push_back({i * 0.01, j * 0.01, 0.5});
  auto w = pw::io::CreatePointWriter(ply, {});
  if (!w || !(*w)->Write(chunk) || !(*w)->Close()) {
    std::fprintf(stderr, "consumer: cannot write %s\n", ply.c_str());
    return 1;
  }
  pw::octree::BuildOptions bo;
  bo.capacity = 500;
  auto built = pw::octree::BuildModel({{ply, [ply] { return pw::octree::OpenAnyReader(ply); }}},
                                      dir + "/model", bo);
  if (!built) {
    std::fprintf(stderr, "consumer: %s\n", built.error().message.c_str());
    return 1;
  }
  auto model = pw::octree::Model::Open(dir + "/model");
  if (!model) {
    std::fprintf(stderr, "consumer: %s\n", model.error().message.c_str());
    return 1;
  }
  const pw::soi::OmniCamera cam;
  const auto px = pw::soi::Project(cam, {1, 0, 0});
  const pw::viewer::PathKey k = pw::viewer::OrbitKey({0, 0, 0}, 2, 0, 0, 1.0);
  std::printf("pointwall %s\npoints %llu\nnodes %zu\nforward pixel %.1f %.1f\norbit x %.1f\n",
              pw::core::Version(), (unsigned long long)model->metadata().total_points,
              model->nodes().size(), px ? px->u : -1.0, px ? px->v : -1.0, k.position.x);
  return 0;
}
