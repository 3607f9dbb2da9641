#pragma once

// A joint estimate of the Teacher's route frame over its last viewframes: a
// sliding-window, bearing-only bundle adjustment of planar poses (x, y, yaw
// per viewframe, in the route frame) and of the landmarks seen from two or
// more of them. Chaining links viewframe to viewframe (teacher.h) adds each
// link's own yaw error (0.3–0.5° where few landmarks are shared); here a
// landmark seen from several viewframes ties all their yaws together, and a
// near landmark's parallax is modelled by its position instead of leaking
// into the rotation, so near landmarks inform the yaw too.
//
// The model. Pose k: position c_k = (x_k, y_k, 0) and yaw ψ_k, body from
// route R_kᵀ with R_k the rotation about the vertical by ψ_k. A landmark is
// stored by inverse depth, anchored at the first window pose a that sees it:
// its route-frame direction m(θ, φ) from c_a (azimuth θ, elevation φ) and
// ρ = 1 / distance, so a far landmark is ρ ≈ 0 and stays well conditioned.
// Pose j sees it along u = R_jᵀ (m + ρ (c_a − c_j)); the residual is the
// angle between u / |u| and the observed body bearing b, as its two
// components in the plane normal to b, over bearing_noise_rad, with a Cauchy
// loss (wrong matches). Gauge: the first pose of the window is fixed (x, y,
// yaw), and the scale comes from the distances the base drove between
// viewframes (soft priors, where the base reports odometry) or, without any,
// from the first baseline's length held at its value (the unit does not
// matter: only the yaws are used). Levenberg-Marquardt on the normal
// equations, the landmarks eliminated by the Schur complement (each is a 3×3
// block), the poses solved densely (3 per viewframe, K ≤ 30).
//
// RouteWindow keeps the window: each new viewframe enters with the yaw the
// Teacher chained for it and a position from the travel direction its
// shared landmarks give against the previous pose; the window is solved and
// the refined yaw of the new viewframe returned. A window whose viewframes
// share too few landmarks, or a solve that would turn the new viewframe by
// more than max_yaw_correction_rad, leaves the poses as they were.
//
// Thread-compatible; plain data, no I/O.

#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include "engine/common/result.h"
#include "engine/geometry/bearing.h"

namespace ltnav::engine {

struct RouteWindowOptions {
  // Viewframes in the window, the newest included (the oldest is fixed).
  int viewframes = 8;
  // Fewer landmarks seen from two or more of the window's viewframes: no
  // refinement (the poses stay as they were).
  int min_shared_landmarks = 8;
  // 1σ of a bearing (the Z∞ estimator's bearing_noise_rad, 0.5°), and the
  // Cauchy loss's scale in those sigmas.
  double bearing_noise_rad = 0.00872664625997164788;
  double cauchy_sigmas = 3.0;
  // Levenberg-Marquardt iterations per solve.
  int max_iterations = 15;
  // The driven distance between two viewframes as a soft prior on their
  // baseline: 1σ = odometry_distance_sd_fraction · distance +
  // odometry_distance_sd_m.
  double odometry_distance_sd_fraction = 0.05;
  double odometry_distance_sd_m = 0.01;
  // A solve that turns the new viewframe further than this from the yaw it
  // came with is refused (the window's poses stay as they were).
  double max_yaw_correction_rad = 0.0523598775598298873;  // 3°

  // Names the field, the value and the rule.
  Status Validate() const;
};

// A planar pose in the route frame.
struct WindowPose {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

// One landmark seen at a viewframe: its track id (the same landmark has the
// same id at every viewframe) and its bearing in the body frame there.
struct WindowObservation {
  uint64_t id = 0;
  Bearing bearing_in_body = Bearing::UnitX();
};

// A window to solve: poses (the first is held fixed), per pose what it saw,
// and per pose the distance the base drove from the previous pose (index 0
// unused; nullopt where unknown).
struct WindowProblem {
  std::vector<WindowPose> poses;
  std::vector<std::vector<WindowObservation>> observations;
  std::vector<std::optional<double>> driven_m;
};

struct WindowSolution {
  std::vector<WindowPose> poses;  // the problem's when not refined
  bool refined = false;
  int landmarks = 0;     // seen from two or more poses
  int observations = 0;  // of those landmarks
  int iterations = 0;    // accepted Levenberg-Marquardt steps
  // The robust cost (Σ Cauchy of the normalised residuals, plus priors)
  // before and after.
  double initial_cost = 0.0;
  double final_cost = 0.0;
  // Observations within cauchy_sigmas of the solution.
  int inlier_observations = 0;
};

// One solve of a window (the model above). `options` must be valid; the
// problem's vectors must have one entry per pose.
WindowSolution SolveRouteWindow(const WindowProblem& problem,
                                const RouteWindowOptions& options);

class RouteWindow {
 public:
  struct Refinement {
    double yaw_rad = 0.0;  // the new viewframe's: refined, or as it came
    bool refined = false;
    int landmarks = 0;
  };

  // `options` must be valid.
  explicit RouteWindow(const RouteWindowOptions& options);

  // A new viewframe with the yaw the caller estimated for it, what it saw,
  // and the distance driven since the previous viewframe (when the base
  // reports it). Solves the window and returns the new viewframe's yaw.
  Refinement Add(double yaw_guess_rad,
                 std::vector<WindowObservation> observations,
                 std::optional<double> driven_m);

  // Forgets every viewframe (a teach that continues elsewhere).
  void Clear() { entries_.clear(); }

  // The window's poses, oldest first.
  std::vector<WindowPose> poses() const;

 private:
  struct Entry {
    WindowPose pose;
    std::vector<WindowObservation> observations;
    std::optional<double> driven_m;
  };

  RouteWindowOptions options_;
  std::deque<Entry> entries_;
};

}  // namespace ltnav::engine
