#include "server/test_renderer.h"

#include <chrono>

namespace pw::server {

namespace {

class TestSceneRenderer final : public viewer::FrameRenderer {
 public:
  TestSceneRenderer(const viewer::RenderSettings& s, const TestSceneOptions& o)
      : settings_(s), options_(o), points_(wall::TestScene(o.seed, o.points)) {}

  core::Result<viewer::FrameStats> Render(const core::View& view,
                                          const core::Frustum& tile) override {
    auto t0 = std::chrono::steady_clock::now();
    wall::PointRenderStats st;
    image_ = wall::RenderPoints(points_, view, tile, settings_.width, settings_.height,
                                options_.splat_radius, &st);
    viewer::FrameStats fs;
    fs.frame = frame_++;
    fs.points_drawn = st.points_drawn;
    fs.frame_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return fs;
  }

  core::Result<image::Image> ReadColor() override { return image_; }

 private:
  viewer::RenderSettings settings_;
  TestSceneOptions options_;
  std::vector<wall::ColoredPoint> points_;
  image::Image image_;
  uint64_t frame_ = 0;
};

}  // namespace

std::unique_ptr<viewer::FrameRenderer> CreateTestSceneRenderer(const viewer::RenderSettings& s,
                                                               const TestSceneOptions& o) {
  return std::make_unique<TestSceneRenderer>(s, o);
}

}  // namespace pw::server
