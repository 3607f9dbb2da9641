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
// Optionally (RouteWindowOptions::odometry_yaw_prior, off by default) the
// wheels' yaw change between consecutive viewframes is a soft prior on
// ψ_k − ψ_{k−1}, its 1σ from the wheels' model (OdometryYawModel,
// route_frame.h). Off because the wheels' error is mostly a bias of the
// base (differing wheel radii: the simulated base's yaw is off by ~1.2°/m,
// 1σ), the same sign at every viewframe, so a prior that trusts them adds
// it up along the route: largest teach yaw drift over seeds 1–3 (tuning)
// went up on 6 of 7 worlds with it (e.g. tune-corridor 1.75° → 2.83°,
// tune-atrium-loop 4.31° → 7.02°, the window as it was then). It helps
// where a window's viewframes share no landmark at all (a unit test shows
// it), which the tuning worlds do not have.
//
// RouteWindow keeps the window: each new viewframe enters with the yaw the
// Teacher chained for it and a position from the travel direction its
// shared landmarks give against the previous pose; its landmarks that no
// other viewframe of the window has are first re-identified by descriptor
// against the window's (RouteWindowOptions::reidentify: tracks break
// between viewframes where texture is sparse or near, and a landmark seen
// again two viewframes later would otherwise tie nothing); the window is
// solved and the refined yaw of the new viewframe returned. A window whose
// viewframes share too few landmarks, or a solve that would turn the new
// viewframe by more than max_yaw_correction_rad, leaves the poses as they
// were.
//
// Thread-compatible; plain data, no I/O.

#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include "engine/common/observation.h"
#include "engine/common/result.h"
#include "engine/geometry/bearing.h"
#include "engine/teach_repeat/route_frame.h"
#include "engine/vision/matcher.h"

namespace ltnav::engine {

struct RouteWindowOptions {
  // Viewframes in the window, the newest included (the oldest is fixed).
  // Largest teach yaw drift over seeds 1–3 (tuning), re-identifying, 6°
  // gate, 8 → 12 → 16 viewframes: indoor-lab 0.44 → 0.40 → 0.43°,
  // outdoor-campus 0.49 → 0.39 → 0.37°, tune-atrium-loop 1.16 → 1.26 →
  // 1.20°, tune-corridor 1.08 → 0.95 → 0.92°, tune-doorways 3.22 → 1.38 →
  // 1.45°, tune-park 0.75 → 0.65 → 0.59°, tune-warehouse 2.79 → 2.47 →
  // 2.46°; a solve takes about twice as long at 12 as at 8 and three times
  // at 16 (indoor-lab: 50, 100, 160 ms on a loaded 2-core machine).
  int viewframes = 12;
  // Older viewframes kept sparse, so that where viewframes come close
  // together (every frame in an open hall with few landmarks) the window
  // still spans metres rather than a few decimetres: the newest
  // dense_viewframes are every viewframe; one that leaves them is dropped
  // from the window when the base drove less than keyframe_spacing_m from
  // the next older viewframe kept (the distances where the base reports
  // them; without, every viewframe is kept). 0: every viewframe (as
  // before). Each slide of the window fixes its oldest pose where the
  // window had it, so a window 1.2 m long (tune-lobby-corridor: a viewframe
  // every 0.1 m, 5-20 landmarks each) adds an error at every 0.1 m; with
  // 0.5 m, 12 viewframes span some 4.5 m. Measured with
  // TeacherOptions::window_all_landmarks (which it needs: without it too
  // few of the kept landmarks are seen 0.5 m apart): see that option.
  // Alone (without it), tune-lobby-corridor clean 13.3, 20.0, 11.4° →
  // 17.6, 8.9, 4.0° (0.5 m) and 13.6, 3.9, 4.5° (1.0 m).
  double keyframe_spacing_m = 0.5;
  int dense_viewframes = 4;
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
  // came with is refused (the window's poses stay as they were). 3° (as
  // before) refused the right correction after a bad first link
  // (tune-warehouse seed 3: the window found −3.7° at the second viewframe
  // and was refused until the eighth, 5.3° of drift; 6° and 10°: 2.8°).
  double max_yaw_correction_rad = 0.104719755119659775;  // 6°
  // The wheels' yaw change between two viewframes (where the base reports
  // odometry) as a soft prior on their relative yaw, 1σ from the wheels'
  // model (route_frame.h: bias per metre and per radian turned, each
  // stretch's share of it taken as independent, plus the random part)
  // times odometry_yaw_sd_scale. Without odometry: no such term.
  bool odometry_yaw_prior = false;
  OdometryYawModel odometry_yaw;
  double odometry_yaw_sd_scale = 1.0;
  // Re-identification inside the window (observations that carry a
  // descriptor): a landmark of the new viewframe whose id no other
  // viewframe of the window has is matched by descriptor (`match`: mutual,
  // ratio test) against the window's landmarks the new viewframe does not
  // have, and one whose route-frame bearing (by the yaws the viewframes
  // came with) is within reidentify_max_angle_rad of the older one takes
  // its id in the window. So a landmark whose track broke between two
  // viewframes still ties their yaws. Largest teach yaw drift over seeds
  // 1–3 (tuning, 8 viewframes, 3° gate), off → on: indoor-lab 0.68 →
  // 0.44°, outdoor-campus 0.97 → 0.49°, tune-atrium-loop 4.31 → 2.71°,
  // tune-corridor 1.75 → 1.08°, tune-doorways 3.88 → 3.22°, tune-park
  // 0.75 → 0.75°, tune-warehouse 5.38 → 5.31° (17–145 landmarks
  // re-identified per viewframe). A 20° gate re-identified more and
  // drifted more on 4 of 7 worlds.
  bool reidentify = true;
  MatchOptions match;
  double reidentify_max_angle_rad = 0.174532925199432958;  // 10°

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
  // For re-identification inside the window (RouteWindowOptions::reidentify).
  std::optional<Descriptor> descriptor;
};

// A window to solve: poses (the first is held fixed), per pose what it saw,
// and per pose the distance the base drove from the previous pose (index 0
// unused; nullopt where unknown) and, optionally (empty: none), the yaw
// the wheels turned from the previous pose.
struct WindowProblem {
  std::vector<WindowPose> poses;
  std::vector<std::vector<WindowObservation>> observations;
  std::vector<std::optional<double>> driven_m;
  std::vector<std::optional<double>> turned_rad;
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
    int reidentified = 0;  // landmarks the window re-identified (new ids)
  };

  // `options` must be valid.
  explicit RouteWindow(const RouteWindowOptions& options);

  // A new viewframe with the yaw the caller estimated for it, what it saw,
  // and the distance driven since the previous viewframe (when the base
  // reports it), and the yaw the wheels turned since then (same). Solves
  // the window and returns the new viewframe's yaw.
  Refinement Add(double yaw_guess_rad,
                 std::vector<WindowObservation> observations,
                 std::optional<double> driven_m,
                 std::optional<double> turned_rad = std::nullopt);

  // Turns every pose of the window about the route frame's origin by
  // `yaw_rad` (the route frame was corrected: the window's shape is kept).
  void Turn(double yaw_rad);
  // Turns the newest viewframe's yaw by `yaw_rad` (the caller corrected
  // it); the others stay. Nothing without a viewframe.
  void TurnNewest(double yaw_rad);

  // Forgets every viewframe (a teach that continues elsewhere).
  void Clear() { entries_.clear(); }

  // The window's poses, oldest first.
  std::vector<WindowPose> poses() const;

 private:
  struct Entry {
    WindowPose pose;
    std::vector<WindowObservation> observations;
    std::optional<double> driven_m;
    std::optional<double> turned_rad;
  };
  // RouteWindowOptions::reidentify for the entry about to be added.
  int Reidentify(double yaw_guess_rad, std::vector<WindowObservation>& seen);

  RouteWindowOptions options_;
  std::deque<Entry> entries_;
};

}  // namespace ltnav::engine
