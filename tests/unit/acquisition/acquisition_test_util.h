// Helpers shared by the acquisition unit tests.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "acquisition/scene.h"
#include "acquisition/simulate.h"

namespace pw::prep::test {

inline sim::Scene SceneFromText(const std::string& text) {
  auto s = sim::ParseScene(text, "test-scene.toml", std::string(PW_SOURCE_DIR) + "/config/scenes");
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error().message);
  if (!s.ok()) return {};
  return std::move(s).value();
}

inline sim::SimulationResult Run(const sim::Scene& s, int threads = 2) {
  sim::SimulateOptions o;
  o.threads = threads;
  auto r = sim::Simulate(s, o);
  EXPECT_TRUE(r.ok());
  return std::move(r).value();
}

}  // namespace pw::prep::test
