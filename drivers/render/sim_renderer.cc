#include "drivers/render/sim_renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>

#include "drivers/sim/random.h"
#include "engine/common/angles.h"
#include "engine/common/validate.h"
#include "engine/geometry/bearing.h"

namespace ltnav::drivers {
namespace {

using engine::kPi;

constexpr int kTextureCells = 4;
constexpr int kTextureSizePx = 32;  // finest level
constexpr int kTextureLevels = 4;   // 32, 16, 8, 4
// Neighbouring cells differ by at least this many grey levels, so every
// inner grid crossing is a corner for BRISK's AGAST test.
constexpr int kMinCellContrast = 60;
constexpr uint64_t kTextureStream = 0x7e47;
// Patches are drawn where they lie at most this far behind the background
// surface (they sit on it, or kSurfaceOffsetM in front of it).
constexpr double kDepthTolFraction = 0.03;
constexpr double kDepthTolM = 0.05;
// Walls are drawn this much longer at both ends than their landmarks
// reach, so the corners of a room close.
constexpr double kWallExtensionM = 0.3;
// Landmarks this far outside the panorama's elevation band may still reach
// into it with their patch.
constexpr double kBandMarginRad = 0.1;
// Grey levels of the background.
constexpr double kMirrorCentreGrey = 12.0;

// The continuous core pixel (column, row) of a body-frame direction.
struct CorePixel {
  double x, y;
};

CorePixel ProjectCore(const engine::Panorama& p, const Eigen::Vector3d& d) {
  const double res = p.options().resolution_rad;
  const double az = std::atan2(d.y(), d.x());
  const double el = std::atan2(d.z(), std::hypot(d.x(), d.y()));
  double x = (kPi - az) / res;
  const double w = p.core_width_px();
  if (x >= w) x -= w;
  if (x < 0.0) x += w;
  return {x, (p.options().elevation_max_rad - el) / res};
}

// x wrapped into (-w/2, w/2].
double WrapColumns(double x, double w) {
  while (x > 0.5 * w) x -= w;
  while (x <= -0.5 * w) x += w;
  return x;
}

// Bilinear sample of an 8-bit texture at continuous texel (tx, ty), pixel
// centres at integers, clamped at the border.
double Sample(const cv::Mat& t, double tx, double ty) {
  tx = std::clamp(tx, 0.0, t.cols - 1.0);
  ty = std::clamp(ty, 0.0, t.rows - 1.0);
  const int x0 = std::min(static_cast<int>(tx), t.cols - 2);
  const int y0 = std::min(static_cast<int>(ty), t.rows - 2);
  const double fx = tx - x0;
  const double fy = ty - y0;
  const uint8_t* r0 = t.ptr<uint8_t>(y0);
  const uint8_t* r1 = t.ptr<uint8_t>(y0 + 1);
  return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) +
         fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
}

// The core (core_width × height) with the seam overlap copied on both
// sides, as engine::Unwarper does for a panorama without overlap.
void AddOverlap(const cv::Mat& core, int overlap, cv::Mat& out) {
  const int w = core.cols;
  const int h = core.rows;
  out.create(h, w + 2 * overlap, CV_8UC1);
  core(cv::Rect(w - overlap, 0, overlap, h))
      .copyTo(out(cv::Rect(0, 0, overlap, h)));
  core.copyTo(out(cv::Rect(overlap, 0, w, h)));
  core(cv::Rect(0, 0, overlap, h))
      .copyTo(out(cv::Rect(overlap + w, 0, overlap, h)));
}

sim::OmniCameraOptions ModelOptions(const sim::OmniCameraOptions& camera,
                                    const engine::Panorama::Options& p) {
  sim::OmniCameraOptions o = camera;
  o.min_elevation_rad =
      std::max(-kPi / 2, p.elevation_min_rad - kBandMarginRad);
  o.max_elevation_rad = std::min(kPi / 2, p.elevation_max_rad + kBandMarginRad);
  return o;
}

}  // namespace

engine::Status SimRendererOptions::Validate() const {
  if (engine::Status s = panorama.Validate(); !s) return s;
  if (engine::Status s = ring.Validate(); !s) {
    engine::Error e = s.error();
    e.pointer = "/ring" + e.pointer;
    return e;
  }
  if (engine::Status s = engine::FirstError({
          engine::RequireInRange("ring_supersample", ring_supersample, 1, 4),
          engine::RequirePositive("patch_scale", patch_scale),
      });
      !s) {
    return s;
  }
  if (!(min_patch_px >= 2.0) || !(max_patch_px >= min_patch_px)) {
    return engine::InvalidArgument(
        "patch sizes must satisfy 2 <= min_patch_px <= max_patch_px, got " +
            engine::FormatNumber(min_patch_px) + " and " +
            engine::FormatNumber(max_patch_px),
        "/min_patch_px");
  }
  return engine::FirstError({
      engine::RequireInRange("blur_sigma_px", blur_sigma_px,
                             engine::Closed(0.0, 5.0)),
      engine::RequireNonNegative("noise_stddev", noise_stddev),
  });
}

SimRenderer::Canvas SimRenderer::MakeCanvas(const engine::Panorama& panorama) {
  Canvas c{panorama, {}, {}};
  const int overlap = panorama.options().overlap_px;
  const double mid_row = 0.5 * panorama.height_px();
  for (int x = 0; x < panorama.core_width_px(); ++x) {
    c.column_azimuth_rad.push_back(
        engine::AzElFromBearing(
            panorama.BearingFromPixel({overlap + x + 0.5, mid_row}))
            .azimuth_rad);
  }
  for (int y = 0; y < panorama.height_px(); ++y) {
    c.row_elevation_rad.push_back(
        engine::AzElFromBearing(
            panorama.BearingFromPixel({overlap + 0.5, y + 0.5}))
            .elevation_rad);
  }
  return c;
}

engine::Result<SimRenderer> SimRenderer::Create(
    const sim::World& world, const sim::OmniCameraOptions& camera,
    const SimRendererOptions& options) {
  if (engine::Status s = options.Validate(); !s) return s.error();
  if (engine::Status s = camera.Validate("/camera"); !s) return s.error();
  engine::Result<engine::Panorama> panorama =
      engine::Panorama::Create(options.panorama);
  if (!panorama) return panorama.error();
  engine::Panorama::Options fine_options = options.panorama;
  fine_options.resolution_rad /= options.ring_supersample;
  fine_options.overlap_px *= options.ring_supersample;
  engine::Result<engine::Panorama> fine =
      engine::Panorama::Create(fine_options);
  if (!fine) return fine.error();
  return SimRenderer(world, camera, options, *panorama, *fine);
}

SimRenderer::SimRenderer(const sim::World& world,
                         const sim::OmniCameraOptions& camera,
                         const SimRendererOptions& options,
                         engine::Panorama panorama, engine::Panorama fine)
    : world_(&world),
      options_(options),
      model_(ModelOptions(camera, options.panorama), world),
      panorama_(panorama),
      canvas_(MakeCanvas(panorama)),
      fine_canvas_(MakeCanvas(fine)) {
  // Walls: the world keeps only their landmarks; the points of one wall
  // share its normal and lie on its plane.
  struct WallGroup {
    Eigen::Vector2d normal;
    double offset_m;
    double t_min, t_max, z_min, z_max;
  };
  std::vector<WallGroup> walls;
  for (const sim::WorldLandmark& l : world.landmarks) {
    if (l.kind != sim::LandmarkKind::kWall || l.normal.isZero()) continue;
    const Eigen::Vector2d p = l.position_m.head<2>();
    const Eigen::Vector2d t(-l.normal.y(), l.normal.x());
    const double offset = l.normal.dot(p);
    auto it = std::find_if(walls.begin(), walls.end(), [&](const WallGroup& g) {
      return (g.normal - l.normal).norm() < 1e-6 &&
             std::abs(g.offset_m - offset) < 0.02;
    });
    if (it == walls.end()) {
      walls.push_back({l.normal, offset, t.dot(p), t.dot(p), l.position_m.z(),
                       l.position_m.z()});
      continue;
    }
    it->t_min = std::min(it->t_min, t.dot(p));
    it->t_max = std::max(it->t_max, t.dot(p));
    it->z_min = std::min(it->z_min, l.position_m.z());
    it->z_max = std::max(it->z_max, l.position_m.z());
  }
  for (size_t i = 0; i < walls.size(); ++i) {
    const WallGroup& g = walls[i];
    const Eigen::Vector2d t(-g.normal.y(), g.normal.x());
    const Eigen::Vector2d base = g.offset_m * g.normal;
    Face f;
    f.a_m = base + (g.t_min - kWallExtensionM) * t;
    f.b_m = base + (g.t_max + kWallExtensionM) * t;
    f.z_min_m = g.z_min < 0.3 ? 0.0 : g.z_min;
    f.z_max_m = g.z_max + 0.05;
    f.normal = g.normal;
    f.grey = 150.0 + 40.0 * sim::HashUniform(world.seed, 1000 + i);
    faces_.push_back(f);
  }
  for (size_t i = 0; i < world.obstacles.size(); ++i) {
    const sim::Obstacle& o = world.obstacles[i];
    const double grey = 70.0 + 50.0 * sim::HashUniform(world.seed, 2000 + i);
    for (size_t k = 0; k < o.footprint_m.size(); ++k) {
      Face f;
      f.a_m = o.footprint_m[k];
      f.b_m = o.footprint_m[(k + 1) % o.footprint_m.size()];
      f.z_min_m = 0.0;
      f.z_max_m = o.height_m;
      const Eigen::Vector2d e = (f.b_m - f.a_m).normalized();
      f.normal = Eigen::Vector2d(e.y(), -e.x());
      f.grey = grey;
      faces_.push_back(f);
    }
  }

  // Landmark textures, seeded by the world and the landmark's id.
  textures_.resize(world.landmarks.size());
  for (size_t id = 0; id < world.landmarks.size(); ++id) {
    sim::Random random(sim::Mix64(world.seed) ^ static_cast<uint64_t>(id),
                       kTextureStream);
    cv::Mat cells(kTextureCells, kTextureCells, CV_8UC1);
    for (int y = 0; y < kTextureCells; ++y) {
      for (int x = 0; x < kTextureCells; ++x) {
        int v = 0;
        for (int attempt = 0; attempt < 16; ++attempt) {
          v = 20 + static_cast<int>(random.Index(216));
          const bool left_ok =
              x == 0 ||
              std::abs(v - cells.at<uint8_t>(y, x - 1)) >= kMinCellContrast;
          const bool up_ok =
              y == 0 ||
              std::abs(v - cells.at<uint8_t>(y - 1, x)) >= kMinCellContrast;
          if (left_ok && up_ok) break;
        }
        cells.at<uint8_t>(y, x) = static_cast<uint8_t>(v);
      }
    }
    Texture& t = textures_[id];
    cv::Mat level;
    cv::resize(cells, level, cv::Size(kTextureSizePx, kTextureSizePx), 0, 0,
               cv::INTER_NEAREST);
    t.levels.push_back(level);
    for (int l = 1; l < kTextureLevels; ++l) {
      cv::Mat smaller;
      cv::resize(t.levels.back(), smaller,
                 cv::Size(level.cols >> l, level.rows >> l), 0, 0,
                 cv::INTER_AREA);
      t.levels.push_back(smaller);
    }
  }

  // Ring pixel -> fine panorama pixel (OpenCV coordinates), the inverse of
  // engine::Unwarper's map.
  const engine::RingCalibration& ring = options_.ring;
  const engine::Panorama& fp = fine_canvas_.panorama;
  cv::Mat map(ring.image_height_px, ring.image_width_px, CV_32FC2);
  ring_mask_.create(ring.image_height_px, ring.image_width_px, CV_8UC1);
  const double handedness = ring.azimuth_counter_clockwise ? 1.0 : -1.0;
  for (int v = 0; v < map.rows; ++v) {
    for (int u = 0; u < map.cols; ++u) {
      const double dx = u + 0.5 - ring.centre_x_px;
      const double dy = ring.centre_y_px - (v + 0.5);
      const double r = std::hypot(dx, dy);
      map.at<cv::Vec2f>(v, u) = cv::Vec2f(-1e4f, -1e4f);
      ring_mask_.at<uint8_t>(v, u) = r < ring.inner_radius_px ? 2 : 0;
      if (r < ring.inner_radius_px || r > ring.outer_radius_px) continue;
      const double az =
          handedness * (std::atan2(dy, dx) - ring.forward_image_angle_rad);
      const double el = ring.ElevationAtRadius(r);
      const std::optional<engine::PanoramaPixel> p = fp.PixelFromBearing(
          engine::BearingFromAzEl(engine::WrapToPi(az), el));
      if (!p) continue;
      map.at<cv::Vec2f>(v, u) = cv::Vec2f(static_cast<float>(p->column - 0.5),
                                          static_cast<float>(p->row - 0.5));
      ring_mask_.at<uint8_t>(v, u) = 1;
    }
  }
  cv::convertMaps(map, cv::noArray(), ring_map_xy_, ring_map_frac_, CV_16SC2);
}

double SimRenderer::PatchSidePx(int32_t id, const PlanarPose& world_from_body,
                                double t_s) const {
  const sim::WorldLandmark& l = world_->landmarks[static_cast<size_t>(id)];
  const double range = (model_.LandmarkPosition(id, t_s) -
                        model_.CameraPosition(world_from_body))
                           .norm();
  return options_.patch_scale * l.size_m / range /
         panorama_.options().resolution_rad;
}

void SimRenderer::RenderCore(const Canvas& canvas,
                             const PlanarPose& world_from_body, double t_s,
                             cv::Mat& core) const {
  const engine::Panorama& p = canvas.panorama;
  const int w = p.core_width_px();
  const int h = p.height_px();
  const double res = p.options().resolution_rad;
  const double el_max = p.options().elevation_max_rad;
  core.create(h, w, CV_8UC1);
  depth_.create(h, w, CV_32FC1);
  const Eigen::Vector3d camera = model_.CameraPosition(world_from_body);
  const double camera_h = camera.z();

  // Floor and ceiling (sky): smooth gradients, no corners.
  for (int y = 0; y < h; ++y) {
    const double el = canvas.row_elevation_rad[static_cast<size_t>(y)];
    double grey;
    float range;
    if (el < 0.0) {
      const double d = camera_h / std::tan(-el);
      grey = 60.0 + 50.0 * (1.0 - std::exp(-d / 6.0));
      range = static_cast<float>(d / std::cos(el));
    } else {
      grey = 205.0 - 45.0 * el / (kPi / 2);
      range = std::numeric_limits<float>::infinity();
    }
    std::fill_n(core.ptr<uint8_t>(y), w,
                static_cast<uint8_t>(std::lround(grey)));
    std::fill_n(depth_.ptr<float>(y), w, range);
  }

  // Walls and obstacle faces, per column far to near.
  std::vector<std::pair<double, size_t>> hits;
  const Eigen::Vector2d c2 = camera.head<2>();
  for (int x = 0; x < w; ++x) {
    const double theta = world_from_body.yaw_rad +
                         canvas.column_azimuth_rad[static_cast<size_t>(x)];
    const Eigen::Vector2d dir(std::cos(theta), std::sin(theta));
    hits.clear();
    for (size_t i = 0; i < faces_.size(); ++i) {
      const Face& f = faces_[i];
      const Eigen::Vector2d e = f.b_m - f.a_m;
      const double den = dir.x() * (-e.y()) - dir.y() * (-e.x());
      if (std::abs(den) < 1e-12) continue;
      const Eigen::Vector2d q = f.a_m - c2;
      // c2 + s·dir = a + u·e  ⇔  s·dir − u·e = q (Cramer's rule).
      const double s = (q.x() * (-e.y()) - q.y() * (-e.x())) / den;
      const double u = (dir.x() * q.y() - dir.y() * q.x()) / den;
      if (s > 1e-3 && u >= 0.0 && u <= 1.0) hits.push_back({s, i});
    }
    std::sort(hits.begin(), hits.end(), std::greater<>());
    for (const auto& [s, i] : hits) {
      const Face& f = faces_[i];
      const double shade = f.grey * (0.6 + 0.4 * std::abs(dir.dot(f.normal)));
      const double top = (el_max - std::atan2(f.z_max_m - camera_h, s)) / res;
      const double bottom =
          (el_max - std::atan2(f.z_min_m - camera_h, s)) / res;
      const int y0 = std::max(0, static_cast<int>(std::floor(top)));
      const int y1 = std::min(h - 1, static_cast<int>(std::floor(bottom)));
      for (int y = y0; y <= y1; ++y) {
        const double cover = std::clamp(
            std::min(y + 1.0, bottom) - std::max<double>(y, top), 0.0, 1.0);
        if (cover <= 0.0) continue;
        uint8_t& px = core.at<uint8_t>(y, x);
        px = static_cast<uint8_t>(
            std::lround(cover * shade + (1.0 - cover) * px));
        if (cover >= 0.5) {
          depth_.at<float>(y, x) = static_cast<float>(
              s / std::cos(canvas.row_elevation_rad[static_cast<size_t>(y)]));
        }
      }
    }
  }

  // Landmark patches, far to near.
  order_.clear();
  for (int32_t id = 0; id < static_cast<int32_t>(world_->landmarks.size());
       ++id) {
    const Eigen::Vector3d position = model_.LandmarkPosition(id, t_s);
    if (!model_.Visible(world_->landmarks[static_cast<size_t>(id)], position,
                        camera))
      continue;
    order_.push_back({(position - camera).norm(), id});
  }
  std::sort(order_.begin(), order_.end(), std::greater<>());
  for (const auto& [range, id] : order_) {
    DrawPatch(canvas, id, model_.LandmarkPosition(id, t_s), camera,
              world_from_body, core);
  }
}

void SimRenderer::DrawPatch(const Canvas& canvas, int32_t id,
                            const Eigen::Vector3d& position_m,
                            const Eigen::Vector3d& camera_m,
                            const PlanarPose& world_from_body,
                            cv::Mat& core) const {
  const sim::WorldLandmark& l = world_->landmarks[static_cast<size_t>(id)];
  const engine::Panorama& p = canvas.panorama;
  const int w = p.core_width_px();
  const int h = p.height_px();
  const double side_m = options_.patch_scale * l.size_m;
  Eigen::Vector2d n = l.normal;
  if (n.isZero()) {  // isotropic: a patch turned towards the camera
    n = (camera_m - position_m).head<2>();
    n = n.norm() > 1e-9 ? Eigen::Vector2d(n.normalized())
                        : Eigen::Vector2d(1.0, 0.0);
  }
  const Eigen::Vector3d t_h(-n.y(), n.x(), 0.0);
  const Eigen::Vector3d t_v(0.0, 0.0, 1.0);
  const double c = std::cos(world_from_body.yaw_rad);
  const double s = std::sin(world_from_body.yaw_rad);
  auto body = [&](const Eigen::Vector3d& x) {
    const Eigen::Vector3d d = x - camera_m;
    return Eigen::Vector3d(c * d.x() + s * d.y(), -s * d.x() + c * d.y(),
                           d.z());
  };
  const CorePixel p0 = ProjectCore(p, body(position_m));
  const CorePixel pu = ProjectCore(p, body(position_m + 0.5 * side_m * t_h));
  const CorePixel pv = ProjectCore(p, body(position_m - 0.5 * side_m * t_v));
  // Pixels per unit of texture coordinate (the whole side), u right, v down.
  Eigen::Vector2d ju(2.0 * WrapColumns(pu.x - p0.x, w), 2.0 * (pu.y - p0.y));
  Eigen::Vector2d jv(2.0 * WrapColumns(pv.x - p0.x, w), 2.0 * (pv.y - p0.y));
  const double scale =
      p.options().resolution_rad / panorama_.options().resolution_rad;
  const double min_px = options_.min_patch_px / scale;
  const double max_px = options_.max_patch_px / scale;
  const double side_px = std::max(ju.norm(), jv.norm());
  if (!(side_px > 1e-6)) return;
  const double grow = std::clamp(side_px, min_px, max_px) / side_px;
  ju *= grow;
  jv *= grow;
  const double det = ju.x() * jv.y() - jv.x() * ju.y();
  if (std::abs(det) < 1e-6) return;  // seen edge-on
  Eigen::Matrix2d inv;
  inv << jv.y() / det, -jv.x() / det, -ju.y() / det, ju.x() / det;
  const double half_x = 0.5 * (std::abs(ju.x()) + std::abs(jv.x())) + 1.0;
  const double half_y = 0.5 * (std::abs(ju.y()) + std::abs(jv.y())) + 1.0;
  const int x0 = static_cast<int>(std::floor(p0.x - half_x));
  const int x1 = static_cast<int>(std::ceil(p0.x + half_x));
  const int y0 = std::max(0, static_cast<int>(std::floor(p0.y - half_y)));
  const int y1 = std::min(h - 1, static_cast<int>(std::ceil(p0.y + half_y)));
  if (y0 > y1) return;
  const double range = (position_m - camera_m).norm();
  const double len_u = ju.norm();
  const double len_v = jv.norm();
  // The texture level whose texels are about a pixel.
  const Texture& texture = textures_[static_cast<size_t>(id)];
  size_t level = 0;
  while (level + 1 < texture.levels.size() &&
         texture.levels[level].cols > 1.5 * std::max(len_u, len_v)) {
    ++level;
  }
  const cv::Mat& t = texture.levels[level];
  for (int y = y0; y <= y1; ++y) {
    uint8_t* row = core.ptr<uint8_t>(y);
    const float* depth = depth_.ptr<float>(y);
    for (int xx = x0; xx <= x1; ++xx) {
      const int x = ((xx % w) + w) % w;
      const Eigen::Vector2d d(WrapColumns(xx + 0.5 - p0.x, w), y + 0.5 - p0.y);
      const Eigen::Vector2d uv = inv * d + Eigen::Vector2d(0.5, 0.5);
      const double edge_px = std::min(std::min(uv.x(), 1.0 - uv.x()) * len_u,
                                      std::min(uv.y(), 1.0 - uv.y()) * len_v);
      const double alpha = std::clamp(edge_px + 0.5, 0.0, 1.0);
      if (alpha <= 0.0) continue;
      if (range > depth[x] * (1.0 + kDepthTolFraction) + kDepthTolM) continue;
      const double value =
          Sample(t, uv.x() * t.cols - 0.5, uv.y() * t.rows - 0.5);
      row[x] = static_cast<uint8_t>(
          std::lround(alpha * value + (1.0 - alpha) * row[x]));
    }
  }
}

void SimRenderer::AddNoise(cv::Mat& image, uint64_t frame_seed) const {
  if (!(options_.noise_stddev > 0.0)) return;
  cv::Mat noise(image.size(), CV_16SC1);
  cv::RNG rng(sim::Mix64(frame_seed + 1));
  rng.fill(noise, cv::RNG::NORMAL, 0.0, options_.noise_stddev);
  cv::Mat sum;
  image.convertTo(sum, CV_16SC1);
  sum += noise;
  sum.convertTo(image, CV_8UC1);
}

void SimRenderer::Blur(cv::Mat& core, double sigma_px) const {
  if (!(sigma_px > 0.0)) return;
  const int margin = static_cast<int>(std::ceil(4.0 * sigma_px)) + 1;
  AddOverlap(core, margin, wrapped_);
  cv::GaussianBlur(wrapped_, wrapped_, cv::Size(0, 0), sigma_px, sigma_px,
                   cv::BORDER_REPLICATE);
  wrapped_(cv::Rect(margin, 0, core.cols, core.rows)).copyTo(core);
}

void SimRenderer::RenderPanorama(const PlanarPose& world_from_body, double t_s,
                                 cv::Mat& out, uint64_t frame_seed) const {
  RenderCore(canvas_, world_from_body, t_s, core_);
  Blur(core_, options_.blur_sigma_px);
  AddNoise(core_, frame_seed);
  AddOverlap(core_, panorama_.options().overlap_px, out);
}

void SimRenderer::RenderRing(const PlanarPose& world_from_body, double t_s,
                             cv::Mat& out, uint64_t frame_seed) const {
  RenderCore(fine_canvas_, world_from_body, t_s, fine_core_);
  Blur(fine_core_, options_.blur_sigma_px * options_.ring_supersample);
  AddOverlap(fine_core_, fine_canvas_.panorama.options().overlap_px,
             fine_full_);
  cv::remap(fine_full_, out, ring_map_xy_, ring_map_frac_, cv::INTER_LINEAR,
            cv::BORDER_CONSTANT, cv::Scalar(0));
  out.setTo(cv::Scalar(kMirrorCentreGrey), ring_mask_ == 2);
  AddNoise(out, frame_seed);
}

}  // namespace ltnav::drivers
