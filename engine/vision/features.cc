#include "engine/vision/features.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "engine/common/angles.h"
#include "engine/common/check.h"
#include "engine/common/validate.h"

namespace ltnav::engine {
namespace {

// The BRISK sampling pattern (Leutenegger et al., ICCV 2011; the radii and
// point counts of OpenCV's default, times its 0.85 factor): concentric rings
// around the keypoint, each point smoothed over a box that grows with the
// ring's spacing.
constexpr int kRings = 5;
constexpr std::array<double, kRings> kRingRadius = {0.0, 2.9, 4.9, 7.4, 10.8};
constexpr std::array<int, kRings> kRingPoints = {1, 10, 14, 15, 20};
constexpr double kPatternFactor = 0.85;
// BRISK keypoints of this diameter use the pattern unscaled.
constexpr double kBasicSizePx = 12.0;
constexpr int kDescriptorBits = 512;

// The threshold moves by (found / target)^kAdaptGain per frame, at most by
// the factor kMaxAdaptStep: fast enough to follow a scene change within a
// few frames, slow enough not to oscillate.
constexpr double kAdaptGain = 0.5;
constexpr double kMaxAdaptStep = 1.5;

// Detection and description run on the 360° core wrapped around by this
// many columns on each side: OpenCV's BRISK drops keypoints whose (scaled)
// pattern reaches the image border, which with only the panorama's overlap
// would empty a band of about two overlaps around the seam.
constexpr int kWrapPx = 40;

struct PatternPoint {
  double x, y;   // at kBasicSizePx
  double sigma;  // smoothing half-width at kBasicSizePx
};

struct Pair {
  int i, j;
};

struct Pattern {
  std::vector<PatternPoint> points;
  std::vector<Pair> pairs;  // kDescriptorBits short-distance pairs
  double radius = 0.0;      // outermost point plus its box, at kBasicSizePx
};

Pattern MakePattern() {
  Pattern p;
  for (int ring = 0; ring < kRings; ++ring) {
    const double r = kRingRadius[ring] * kPatternFactor;
    const int n = kRingPoints[ring];
    // Half the spacing of neighbouring points on the ring, as BRISK smooths.
    const double sigma = ring == 0 ? 0.5 : std::max(0.5, kPi * r / n);
    for (int k = 0; k < n; ++k) {
      // Odd rings are offset by half a step, as in BRISK.
      const double a = 2.0 * kPi * (k + 0.5 * (ring % 2)) / n;
      p.points.push_back({r * std::cos(a), r * std::sin(a), sigma});
      p.radius = std::max(p.radius, r + sigma);
    }
  }
  // BRISK's descriptor compares short-distance pairs; take the 512 shortest
  // (ties by index, so the bit order is fixed).
  struct Candidate {
    double d;
    Pair pair;
  };
  std::vector<Candidate> candidates;
  for (int i = 0; i < static_cast<int>(p.points.size()); ++i) {
    for (int j = i + 1; j < static_cast<int>(p.points.size()); ++j) {
      candidates.push_back({std::hypot(p.points[i].x - p.points[j].x,
                                       p.points[i].y - p.points[j].y),
                            {i, j}});
    }
  }
  std::stable_sort(
      candidates.begin(), candidates.end(),
      [](const Candidate& a, const Candidate& b) { return a.d < b.d; });
  LTNAV_CHECK(candidates.size() >= kDescriptorBits) << candidates.size();
  for (int k = 0; k < kDescriptorBits; ++k)
    p.pairs.push_back(candidates[k].pair);
  return p;
}

const Pattern& BriskPattern() {
  static const Pattern pattern = MakePattern();
  return pattern;
}

// The mean over a (2h+1)² box from an integral image (CV_32S).
inline int BoxMean(const cv::Mat& integral, int u, int v, int h) {
  const int x0 = u - h, y0 = v - h, x1 = u + h + 1, y1 = v + h + 1;
  const int sum = integral.at<int>(y1, x1) - integral.at<int>(y0, x1) -
                  integral.at<int>(y1, x0) + integral.at<int>(y0, x0);
  const int area = (2 * h + 1) * (2 * h + 1);
  return sum / area;
}

// Copies the core of `panorama_image` into `padded` with kWrapPx columns of
// wrap-around on each side. Column x of `padded` is column
// x - kWrapPx + overlap of the panorama.
void WrapCore(const cv::Mat& panorama_image, const Panorama& p,
              cv::Mat& padded) {
  const int core = p.core_width_px();
  const int rows = p.height_px();
  const cv::Mat core_image =
      panorama_image(cv::Rect(p.options().overlap_px, 0, core, rows));
  padded.create(rows, core + 2 * kWrapPx, CV_8UC1);
  core_image(cv::Rect(core - kWrapPx, 0, kWrapPx, rows))
      .copyTo(padded(cv::Rect(0, 0, kWrapPx, rows)));
  core_image.copyTo(padded(cv::Rect(kWrapPx, 0, core, rows)));
  core_image(cv::Rect(0, 0, kWrapPx, rows))
      .copyTo(padded(cv::Rect(kWrapPx + core, 0, kWrapPx, rows)));
}

}  // namespace

// OpenCV's BRISK::detect also computes each keypoint's orientation with the
// full sampling pattern, and creating the full pattern's rotation tables
// takes ~0.4 s. The detector gets a minimal pattern instead: detection
// (AGAST scores, non-maximum suppression, refinement) is unchanged, the
// unused orientation becomes cheap (detect 13 -> 3 ms on a 800x172 panorama,
// create 360 -> 40 ms). The full pattern is built only for oriented BRISK.
const std::vector<float> kDetectorRadii = {0.0f, 2.0f};
const std::vector<int> kDetectorPoints = {1, 6};

struct FeatureExtractor::Impl {
  cv::Ptr<cv::BRISK> detector;
  cv::Ptr<cv::BRISK> oriented;  // upright == false only
  cv::Mat padded;               // core wrapped by kWrapPx on both sides
  cv::Mat integral;
  std::vector<cv::KeyPoint> keypoints;
};

Status FeatureOptions::Validate() const {
  if (Status s = RequireAtLeast("target_count", target_count, 1); !s) return s;
  if (min_threshold < 1 || max_threshold < min_threshold) {
    return InvalidArgument(
        "thresholds must satisfy 1 <= min_threshold <= "
        "max_threshold, got " +
            std::to_string(min_threshold) + " and " +
            std::to_string(max_threshold),
        "/min_threshold");
  }
  if (initial_threshold < min_threshold || initial_threshold > max_threshold) {
    return InvalidArgument(
        "initial_threshold must be in [min_threshold, "
        "max_threshold], got " +
            std::to_string(initial_threshold),
        "/initial_threshold");
  }
  return FirstError({
      RequireAtLeast("max_count_factor", max_count_factor, 1.0),
      RequireInRange("octaves", octaves, 0, 4),
  });
}

FeatureExtractor::FeatureExtractor(const FeatureOptions& options,
                                   const Panorama& panorama)
    : options_(options),
      panorama_(panorama),
      threshold_(options.initial_threshold),
      impl_(std::make_unique<Impl>()) {
  impl_->detector = cv::BRISK::create(threshold_, options.octaves,
                                      kDetectorRadii, kDetectorPoints);
  if (!options.upright) {
    impl_->oriented = cv::BRISK::create(threshold_, options.octaves);
  }
}

FeatureExtractor::~FeatureExtractor() = default;
FeatureExtractor::FeatureExtractor(FeatureExtractor&&) noexcept = default;
FeatureExtractor& FeatureExtractor::operator=(FeatureExtractor&&) noexcept =
    default;

Result<FeatureExtractor> FeatureExtractor::Create(const FeatureOptions& options,
                                                  const Panorama& panorama) {
  if (Status s = options.Validate(); !s) return s.error();
  if (panorama.core_width_px() < kWrapPx) {
    return InvalidArgument("panorama must be at least " +
                           std::to_string(kWrapPx) + " columns wide, got " +
                           std::to_string(panorama.core_width_px()));
  }
  return FeatureExtractor(options, panorama);
}

std::vector<PanoramaFeature> FeatureExtractor::Detect(
    const cv::Mat& panorama_image) {
  LTNAV_CHECK(panorama_image.type() == CV_8UC1 &&
              panorama_image.cols == panorama_.width_px() &&
              panorama_image.rows == panorama_.height_px())
      << "panorama image " << panorama_image.cols << "x" << panorama_image.rows;
  impl_->detector->setThreshold(threshold_);
  impl_->keypoints.clear();
  WrapCore(panorama_image, panorama_, impl_->padded);
  impl_->detector->detect(impl_->padded, impl_->keypoints);
  const size_t found = impl_->keypoints.size();
  // Back to panorama columns.
  const float to_panorama =
      static_cast<float>(panorama_.options().overlap_px - kWrapPx);
  for (cv::KeyPoint& k : impl_->keypoints) k.pt.x += to_panorama;

  // The seam: a keypoint outside the core is a copy of one inside it.
  const double core_begin = panorama_.options().overlap_px;
  const double core_end = core_begin + panorama_.core_width_px();
  std::vector<PanoramaFeature> features;
  features.reserve(found);
  for (const cv::KeyPoint& k : impl_->keypoints) {
    const double column = k.pt.x + 0.5;
    if (column < core_begin || column >= core_end) continue;
    PanoramaFeature f;
    f.pixel = {column, k.pt.y + 0.5};
    f.size_px = k.size;
    f.response = k.response;
    features.push_back(f);
  }
  std::stable_sort(features.begin(), features.end(),
                   [](const PanoramaFeature& a, const PanoramaFeature& b) {
                     return a.response > b.response;
                   });
  const size_t cap = static_cast<size_t>(
      std::lround(options_.max_count_factor * options_.target_count));
  if (features.size() > cap) features.resize(cap);

  // Adapt on the core count before the cap, so the cap does not hide a
  // threshold that is far too low.
  size_t core_found = 0;
  for (const cv::KeyPoint& k : impl_->keypoints) {
    const double column = k.pt.x + 0.5;
    core_found += column >= core_begin && column < core_end;
  }
  const double ratio = std::max<double>(core_found, 1) / options_.target_count;
  const double step = std::clamp(std::pow(ratio, kAdaptGain),
                                 1.0 / kMaxAdaptStep, kMaxAdaptStep);
  int next = static_cast<int>(std::lround(threshold_ * step));
  if (next == threshold_ && ratio > 1.1) ++next;  // integer steps near 1
  if (next == threshold_ && ratio < 0.9) --next;
  threshold_ = std::clamp(next, options_.min_threshold, options_.max_threshold);
  return features;
}

void FeatureExtractor::Describe(const cv::Mat& panorama_image,
                                std::vector<PanoramaFeature>& features) {
  LTNAV_CHECK(panorama_image.type() == CV_8UC1 &&
              panorama_image.cols == panorama_.width_px() &&
              panorama_image.rows == panorama_.height_px())
      << "panorama image " << panorama_image.cols << "x" << panorama_image.rows;
  WrapCore(panorama_image, panorama_, impl_->padded);
  const cv::Mat& padded = impl_->padded;
  // Panorama column -> padded column (OpenCV pixel coordinates).
  const double to_padded = kWrapPx - panorama_.options().overlap_px - 0.5;
  if (!options_.upright) {
    // OpenCV's oriented BRISK, for comparison with U-BRISK.
    std::vector<cv::KeyPoint> keypoints;
    for (const PanoramaFeature& f : features) {
      keypoints.emplace_back(static_cast<float>(f.pixel.column + to_padded),
                             static_cast<float>(f.pixel.row - 0.5),
                             static_cast<float>(f.size_px), -1.0f,
                             static_cast<float>(f.response));
    }
    cv::Mat descriptors;
    impl_->oriented->compute(padded, keypoints, descriptors);
    std::vector<PanoramaFeature> described;
    for (int i = 0; i < static_cast<int>(keypoints.size()); ++i) {
      PanoramaFeature f;
      f.pixel = {keypoints[i].pt.x - to_padded, keypoints[i].pt.y + 0.5};
      f.size_px = keypoints[i].size;
      f.response = keypoints[i].response;
      std::copy_n(descriptors.ptr<uint8_t>(i), 64, f.descriptor.bytes.begin());
      described.push_back(f);
    }
    features = std::move(described);
    return;
  }

  // U-BRISK: the pattern unrotated, scaled by the keypoint size.
  const Pattern& pattern = BriskPattern();
  cv::integral(padded, impl_->integral, CV_32S);
  std::vector<int> intensity(pattern.points.size());
  size_t kept = 0;
  for (PanoramaFeature& f : features) {
    const double scale = f.size_px / kBasicSizePx;
    const double u0 = f.pixel.column + to_padded;  // OpenCV coordinates
    const double v0 = f.pixel.row - 0.5;
    const double reach = pattern.radius * scale + 1.0;
    if (u0 - reach < 0.0 || v0 - reach < 0.0 || u0 + reach >= padded.cols - 1 ||
        v0 + reach >= padded.rows - 1) {
      continue;  // the pattern would leave the image
    }
    for (size_t k = 0; k < pattern.points.size(); ++k) {
      const PatternPoint& p = pattern.points[k];
      const int u = static_cast<int>(std::lround(u0 + p.x * scale));
      const int v = static_cast<int>(std::lround(v0 + p.y * scale));
      const int h = static_cast<int>(std::lround(p.sigma * scale - 0.5));
      intensity[k] = BoxMean(impl_->integral, u, v, std::max(h, 0));
    }
    f.descriptor = Descriptor{};
    for (int bit = 0; bit < kDescriptorBits; ++bit) {
      const Pair& pair = pattern.pairs[bit];
      if (intensity[pair.j] > intensity[pair.i]) {
        f.descriptor.bytes[bit / 8] |= static_cast<uint8_t>(1u << (bit % 8));
      }
    }
    features[kept++] = f;
  }
  features.resize(kept);
}

std::vector<LandmarkObservation> FeatureExtractor::ToLandmarks(
    const std::vector<PanoramaFeature>& features) const {
  std::vector<LandmarkObservation> landmarks;
  landmarks.reserve(features.size());
  for (const PanoramaFeature& f : features) {
    landmarks.push_back({panorama_.BearingFromPixel(f.pixel), f.descriptor});
  }
  return landmarks;
}

}  // namespace ltnav::engine
