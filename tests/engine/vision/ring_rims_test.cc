// EstimateRingCalibration on every shared catadioptric set against the
// hand-measured rims in tests/data/rims (see its README): the originals and
// shifted, cropped and scaled copies, the truth moved with each copy so a
// constant answer cannot pass. Slow (some 60 image estimates per copy), so
// under the `vision` label, not `unit`. Prints the per-set table.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "engine/vision/ring_estimator.h"
#include "tests/support/shared_data.h"
#include "tests/support/source_dir.h"

namespace ltnav::engine {
namespace {

constexpr double kCentreTolFraction = 0.02;
constexpr double kRadiusTolFraction = 0.015;

struct Rim {
  std::string set;
  int first = 0, last = 0;
  double cx = 0, cy = 0, r = 0;  // cy < 0: not measured
  std::string role;
};

std::vector<Rim> ReadRims() {
  std::ifstream in(ltnav::test::SourceDir() + "/tests/data/rims/rims.csv");
  std::vector<Rim> rims;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::stringstream s(line);
    Rim rim;
    std::string field;
    std::getline(s, rim.set, ',');
    std::getline(s, field, ',');
    rim.first = std::stoi(field);
    std::getline(s, field, ',');
    rim.last = std::stoi(field);
    std::getline(s, field, ',');
    rim.cx = std::stod(field);
    std::getline(s, field, ',');
    rim.cy = std::stod(field);
    std::getline(s, field, ',');
    rim.r = std::stod(field);
    std::getline(s, rim.role, ',');
    rims.push_back(rim);
  }
  return rims;
}

std::string ImageName(const std::string& set, int i) {
  char name[64];
  if (set == "mini_omni") std::snprintf(name, sizeof name, "MiniOmni%d.jpg", i);
  if (set == "vmr") std::snprintf(name, sizeof name, "VMRImage%d.jpg", i);
  if (set == "mei_parabolic")
    std::snprintf(name, sizeof name, "imgMei_%03d.jpg", i);
  if (set == "kaidan_omni")
    std::snprintf(name, sizeof name, "KaidanOmni%d.jpg", i);
  return name;
}

// A copy of the image and the rim moved with it.
struct Copy {
  const char* name;
  cv::Mat (*make)(const cv::Mat&);
  double dx, dy, scale;
};

cv::Mat Same(const cv::Mat& m) { return m; }
cv::Mat Shift(const cv::Mat& m) {
  cv::Mat out;
  const cv::Mat t = (cv::Mat_<double>(2, 3) << 1, 0, 37, 0, 1, -23);
  cv::warpAffine(m, out, t, cv::Size(m.cols + 60, m.rows + 20),
                 cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out;
}
cv::Mat Crop(const cv::Mat& m) {
  return m(cv::Rect(40, 15, m.cols - 65, m.rows - 15)).clone();
}
cv::Mat Small(const cv::Mat& m) {
  cv::Mat out;
  cv::resize(m, out, cv::Size(), 0.8, 0.8, cv::INTER_AREA);
  return out;
}
cv::Mat Large(const cv::Mat& m) {
  cv::Mat out;
  cv::resize(m, out, cv::Size(), 1.5, 1.5, cv::INTER_LINEAR);
  return out;
}

const Copy kCopies[] = {{"original", Same, 0, 0, 1.0},
                        {"shift+37-23", Shift, 37, -23, 1.0},
                        {"crop", Crop, -40, -15, 1.0},
                        {"scale0.8", Small, 0, 0, 0.8},
                        {"scale1.5", Large, 0, 0, 1.5}};

struct Tally {
  int right = 0, refused = 0, wrong = 0;
  std::vector<std::string> wrong_names;
};

TEST(RingRims, SharedSetsRightOrRefusedNeverWrong) {
  if (!test::HaveCatadioptricSamples()) GTEST_SKIP() << test::kNoSamplesMessage;
  const std::vector<Rim> rims = ReadRims();
  ASSERT_EQ(rims.size(), 4u) << "tests/data/rims/rims.csv";
  RingEstimateOptions options;
  options.margin_fraction = 0.0;
  std::map<std::pair<std::string, std::string>, Tally> tallies;
  std::printf("%-14s %-12s %5s %7s %5s\n", "set", "copy", "right", "refused",
              "wrong");
  for (const Rim& rim : rims) {
    for (const Copy& copy : kCopies) {
      Tally& t = tallies[{rim.set, copy.name}];
      for (int i = rim.first; i <= rim.last; ++i) {
        const std::string name = ImageName(rim.set, i);
        const cv::Mat original = cv::imread(
            (test::CatadioptricSamplesDir() / rim.set / name).string(),
            cv::IMREAD_GRAYSCALE);
        ASSERT_FALSE(original.empty()) << name;
        const cv::Mat image = copy.make(original);
        const double cx = (rim.cx + copy.dx) * copy.scale;
        const double cy = (rim.cy + copy.dy) * copy.scale;
        const double r = rim.r * copy.scale;
        const Result<RingCalibration> c =
            EstimateRingCalibration(image, options);
        if (!c) {
          EXPECT_EQ(c.error().code, ErrorCode::kFailedPrecondition) << name;
          EXPECT_NE(c.error().message.find("no mirror rim found"),
                    std::string::npos)
              << c.error().message;
          ++t.refused;
          continue;
        }
        const bool right =
            std::abs(c->centre_x_px - cx) < kCentreTolFraction * r &&
            (rim.cy < 0.0 ||
             std::abs(c->centre_y_px - cy) < kCentreTolFraction * r) &&
            std::abs(c->outer_radius_px - r) < kRadiusTolFraction * r;
        if (right) {
          ++t.right;
        } else {
          ++t.wrong;
          t.wrong_names.push_back(name + " (" + std::to_string(c->centre_x_px) +
                                  ", " + std::to_string(c->centre_y_px) +
                                  ") r " + std::to_string(c->outer_radius_px));
        }
      }
      std::printf("%-14s %-12s %5d %7d %5d\n", rim.set.c_str(), copy.name,
                  t.right, t.refused, t.wrong);
    }
  }
  for (const auto& [key, t] : tallies) {
    // Known, in the dark-surround path (not the texture boundary's): one
    // KaidanOmni image at 0.8x and one at 1.5x get the housing's edge. Every
    // other set and copy must be right or refused.
    const int allowed =
        key.first == "kaidan_omni" && (key.second == std::string("scale0.8") ||
                                       key.second == std::string("scale1.5"))
            ? 1
            : 0;
    std::string names;
    for (const std::string& n : t.wrong_names) names += " " + n;
    EXPECT_LE(t.wrong, allowed)
        << key.first << " " << key.second << ":" << names;
  }
  // The mirror without a dark surround: at least 12 of its 15 images found,
  // on the original and on every copy.
  for (const Copy& copy : kCopies) {
    EXPECT_GE((tallies[{"mini_omni", copy.name}].right), 12) << copy.name;
  }
  // The dark-surround sets stay as good as they were.
  EXPECT_GE((tallies[{"mei_parabolic", "original"}].right), 10);
  EXPECT_GE((tallies[{"vmr", "original"}].right), 9);
  EXPECT_GE((tallies[{"kaidan_omni", "original"}].right), 16);
}

}  // namespace
}  // namespace ltnav::engine
