// Pose refinement of a Sea of Images capture from its fiducial observations (paper 002): per view,
// Levenberg-Marquardt over (x, y, heading) minimising the sum of squared pixel residuals between
// the observations and the fiducials projected through the capture's camera (soi::Project); the
// fiducial positions are known and the eye height is kept. docs/tools/capture-refine.md.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "core/result.h"
#include "soi/capture.h"

namespace pw::prep::sim {

struct RefineOptions {
  int min_observations = 2;  // views with fewer are left as they are (3 unknowns, 2 residuals each)
  int max_iterations = 50;
};

struct ViewRefinement {
  enum class Outcome { kRefined, kTooFewObservations, kIllConditioned } outcome;
  int observations = 0;                  // usable ones (known fiducial, projectable)
  double rms_before = 0, rms_after = 0;  // pixels
  int iterations = 0;
};

struct RefineReport {
  std::vector<ViewRefinement> views;
  size_t refined = 0, too_few = 0, ill_conditioned = 0;
  std::vector<int> unseen_fiducials;      // fiducials observed by no view
  int unknown_fiducial_observations = 0;  // observations of an id the capture does not list
  int unprojectable_observations = 0;     // markers the camera cannot see from the stored pose
  // Against the ground truth (all views with truth): RMS horizontal position error (m) and
  // RMS heading error (degrees), before and after.
  bool has_truth = false;
  double position_rms_before = 0, position_rms_after = 0;
  double heading_rms_before_deg = 0, heading_rms_after_deg = 0;
};

// Refines capture.views[].position (x, y) and heading in place.
RefineReport RefineCapture(soi::Capture& capture, const RefineOptions& opt = {});

// RMS position (x, y) and heading errors of the views with truth; false when none has truth.
bool PoseErrors(const soi::Capture& capture, double& position_rms, double& heading_rms_deg);

}  // namespace pw::prep::sim
