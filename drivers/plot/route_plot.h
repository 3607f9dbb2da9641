#pragma once

// A top-down plot of a teach/repeat experiment, like the paper's Fig. 6/7:
// the world's landmarks faint, the taught path, where its viewframes were
// recorded, and one repeat path per run (trim level), with metre axes and a
// legend, written as a PNG. OpenCV-free header; the drawing lives in the .cc.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "engine/common/result.h"

namespace ltnav::drivers {

struct RoutePlotSeries {
  std::string label;                    // "trim 2 (goal)", legend text
  std::vector<Eigen::Vector2d> path_m;  // world frame
  // The run's (pruned) viewframes, world frame; drawn as small markers.
  std::vector<Eigen::Vector2d> viewframes_m;
};

struct RoutePlot {
  std::string title;
  std::vector<Eigen::Vector2d> landmarks_m;  // drawn faint
  std::vector<Eigen::Vector2d> taught_path_m;
  std::vector<Eigen::Vector2d> taught_viewframes_m;
  std::vector<RoutePlotSeries> series;
  int width_px = 1200;
  int height_px = 900;
};

// Draws `plot` and writes it to `path` as a PNG of width_px × height_px.
// The view fits the paths with a margin (landmarks beyond it are clipped),
// equal scale on both axes. kInvalidArgument for a size below 200 px or an
// empty taught path; kUnavailable when the file cannot be written.
engine::Status WriteRoutePlot(const RoutePlot& plot, const std::string& path);
// The same drawing as PNG bytes (for an HTTP answer); the same
// kInvalidArgument, kInternal when the encoder fails.
engine::Result<std::vector<uint8_t>> EncodeRoutePlotPng(const RoutePlot& plot);

}  // namespace ltnav::drivers
