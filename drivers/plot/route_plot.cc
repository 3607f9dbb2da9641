#include "drivers/plot/route_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

namespace ltnav::drivers {
namespace {

constexpr int kMinSizePx = 200;
// Margins: room for the tick labels left and below, the title above.
constexpr int kLeftPx = 70;
constexpr int kRightPx = 20;
constexpr int kTopPx = 40;
constexpr int kBottomPx = 50;
// Around the paths: this fraction of their extent, at least kMinPadM.
constexpr double kPadFraction = 0.15;
constexpr double kMinPadM = 1.5;

// BGR. Fig. 6 of the paper: taught path green, viewframes blue; the repeat
// runs get one colour each.
const cv::Scalar kWhite(255, 255, 255);
const cv::Scalar kBlack(0, 0, 0);
const cv::Scalar kGrid(235, 235, 235);
const cv::Scalar kLandmark(200, 200, 200);
const cv::Scalar kTaught(40, 160, 40);
const cv::Scalar kTaughtViewframe(200, 80, 0);
const std::vector<cv::Scalar> kSeriesColours = {
    {30, 30, 220}, {0, 140, 255}, {180, 40, 160}, {160, 120, 0},
    {60, 60, 60},  {0, 200, 200}, {120, 60, 200}, {90, 160, 230},
};

// World metres → pixels, equal scale on both axes, y up.
struct View {
  double min_x = 0.0;
  double min_y = 0.0;
  double scale_px_per_m = 1.0;
  int origin_x_px = 0;  // pixel of min_x
  int origin_y_px = 0;  // pixel of min_y

  cv::Point ToPx(const Eigen::Vector2d& p) const {
    return {static_cast<int>(
                std::lround(origin_x_px + (p.x() - min_x) * scale_px_per_m)),
            static_cast<int>(
                std::lround(origin_y_px - (p.y() - min_y) * scale_px_per_m))};
  }
};

void Extend(const std::vector<Eigen::Vector2d>& points, Eigen::Vector2d& lo,
            Eigen::Vector2d& hi) {
  for (const Eigen::Vector2d& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
}

View FitView(const RoutePlot& plot, int plot_w_px, int plot_h_px) {
  Eigen::Vector2d lo = plot.taught_path_m.front();
  Eigen::Vector2d hi = lo;
  Extend(plot.taught_path_m, lo, hi);
  Extend(plot.taught_viewframes_m, lo, hi);
  for (const RoutePlotSeries& s : plot.series) Extend(s.path_m, lo, hi);
  // Room around the route for the landmarks near it; far ones are clipped
  // (a campus's buildings would shrink the route to a corner).
  const double pad_m = std::max(kMinPadM, kPadFraction * (hi - lo).maxCoeff());
  lo -= Eigen::Vector2d::Constant(pad_m);
  const Eigen::Vector2d span = hi - lo + Eigen::Vector2d::Constant(pad_m);
  View view;
  view.scale_px_per_m = std::min(plot_w_px / span.x(), plot_h_px / span.y());
  // Centre the data in the plot area.
  const double extra_x_m = plot_w_px / view.scale_px_per_m - span.x();
  const double extra_y_m = plot_h_px / view.scale_px_per_m - span.y();
  view.min_x = lo.x() - extra_x_m / 2.0;
  view.min_y = lo.y() - extra_y_m / 2.0;
  view.origin_x_px = kLeftPx;
  view.origin_y_px = kTopPx + plot_h_px;
  return view;
}

// 1, 2 or 5 times a power of ten, giving about `target` ticks over `span`.
double TickStep(double span_m, int target) {
  const double raw = span_m / std::max(target, 1);
  const double decade = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double f : {1.0, 2.0, 5.0, 10.0}) {
    if (f * decade >= raw) return f * decade;
  }
  return 10.0 * decade;
}

std::string TickLabel(double v, double step) {
  char text[32];
  std::snprintf(text, sizeof(text), step < 1.0 ? "%.1f" : "%.0f",
                std::abs(v) < 1e-9 ? 0.0 : v);
  return text;
}

void DrawAxes(cv::Mat& image, const View& view, int plot_w_px, int plot_h_px) {
  const cv::Rect area(kLeftPx, kTopPx, plot_w_px, plot_h_px);
  const double max_x = view.min_x + plot_w_px / view.scale_px_per_m;
  const double max_y = view.min_y + plot_h_px / view.scale_px_per_m;
  const double step = TickStep(std::max(max_x - view.min_x, max_y - view.min_y),
                               /*target=*/10);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  for (double x = std::ceil(view.min_x / step) * step; x <= max_x; x += step) {
    const int px = view.ToPx({x, view.min_y}).x;
    cv::line(image, {px, area.y}, {px, area.y + area.height}, kGrid, 1);
    cv::line(image, {px, area.y + area.height}, {px, area.y + area.height + 5},
             kBlack, 1);
    cv::putText(image, TickLabel(x, step), {px - 12, area.y + area.height + 20},
                font, 0.45, kBlack, 1, cv::LINE_AA);
  }
  for (double y = std::ceil(view.min_y / step) * step; y <= max_y; y += step) {
    const int py = view.ToPx({view.min_x, y}).y;
    cv::line(image, {area.x, py}, {area.x + area.width, py}, kGrid, 1);
    cv::line(image, {area.x - 5, py}, {area.x, py}, kBlack, 1);
    cv::putText(image, TickLabel(y, step), {area.x - 45, py + 5}, font, 0.45,
                kBlack, 1, cv::LINE_AA);
  }
  cv::rectangle(image, area, kBlack, 1);
  cv::putText(image, "x [m]",
              {area.x + area.width / 2 - 20, area.y + area.height + 42}, font,
              0.5, kBlack, 1, cv::LINE_AA);
  cv::putText(image, "y [m]", {5, area.y - 10}, font, 0.5, kBlack, 1,
              cv::LINE_AA);
}

void DrawPath(cv::Mat& image, const View& view,
              const std::vector<Eigen::Vector2d>& path_m,
              const cv::Scalar& colour, int thickness) {
  std::vector<cv::Point> points;
  points.reserve(path_m.size());
  for (const Eigen::Vector2d& p : path_m) points.push_back(view.ToPx(p));
  if (points.size() >= 2) {
    cv::polylines(image, points, /*isClosed=*/false, colour, thickness,
                  cv::LINE_AA);
  }
}

void DrawAsterisk(cv::Mat& image, cv::Point c, int r,
                  const cv::Scalar& colour) {
  cv::line(image, {c.x - r, c.y}, {c.x + r, c.y}, colour, 1, cv::LINE_AA);
  cv::line(image, {c.x, c.y - r}, {c.x, c.y + r}, colour, 1, cv::LINE_AA);
  cv::line(image, {c.x - r * 7 / 10, c.y - r * 7 / 10},
           {c.x + r * 7 / 10, c.y + r * 7 / 10}, colour, 1, cv::LINE_AA);
  cv::line(image, {c.x - r * 7 / 10, c.y + r * 7 / 10},
           {c.x + r * 7 / 10, c.y - r * 7 / 10}, colour, 1, cv::LINE_AA);
}

enum class Marker { kLine, kAsterisk, kDot };

struct LegendEntry {
  std::string label;
  cv::Scalar colour;
  Marker marker;
};

// Draws the legend into the corner of `area` (image pixels) that covers the
// fewest of `avoid_px`.
void DrawLegend(cv::Mat& image, const std::vector<LegendEntry>& entries,
                const cv::Rect& area, const std::vector<cv::Point>& avoid_px) {
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  const double font_scale = 0.45;
  int text_w = 0;
  for (const LegendEntry& e : entries) {
    int baseline = 0;
    text_w = std::max(
        text_w, cv::getTextSize(e.label, font, font_scale, 1, &baseline).width);
  }
  const int row_h = 20;
  const int box_w = text_w + 50;
  const int box_h = row_h * static_cast<int>(entries.size()) + 10;
  const int left = area.x + 10;
  const int right = area.x + area.width - box_w - 10;
  const int top = area.y + 10;
  const int bottom = area.y + area.height - box_h - 10;
  cv::Rect box(right, top, box_w, box_h);
  size_t fewest = avoid_px.size() + 1;
  for (const cv::Point corner :
       {cv::Point(right, top), cv::Point(left, top), cv::Point(right, bottom),
        cv::Point(left, bottom)}) {
    const cv::Rect candidate(corner.x, corner.y, box_w, box_h);
    size_t covered = 0;
    for (const cv::Point& p : avoid_px) covered += candidate.contains(p);
    if (covered < fewest) {
      fewest = covered;
      box = candidate;
    }
  }
  cv::rectangle(image, box, kWhite, cv::FILLED);
  cv::rectangle(image, box, kBlack, 1);
  for (size_t i = 0; i < entries.size(); ++i) {
    const LegendEntry& e = entries[i];
    const int y = box.y + 15 + row_h * static_cast<int>(i);
    const cv::Point a(box.x + 8, y);
    const cv::Point b(box.x + 36, y);
    switch (e.marker) {
      case Marker::kLine:
        cv::line(image, a, b, e.colour, 2, cv::LINE_AA);
        break;
      case Marker::kAsterisk:
        DrawAsterisk(image, (a + b) / 2, 5, e.colour);
        break;
      case Marker::kDot:
        cv::circle(image, (a + b) / 2, 2, e.colour, cv::FILLED);
        break;
    }
    cv::putText(image, e.label, {box.x + 44, y + 5}, font, font_scale, kBlack,
                1, cv::LINE_AA);
  }
}

}  // namespace

namespace {

engine::Result<cv::Mat> DrawRoutePlot(const RoutePlot& plot) {
  if (plot.width_px < kMinSizePx || plot.height_px < kMinSizePx) {
    return engine::InvalidArgument(
        "plot size must be at least " + std::to_string(kMinSizePx) + " x " +
        std::to_string(kMinSizePx) + " px, got " +
        std::to_string(plot.width_px) + " x " + std::to_string(plot.height_px));
  }
  if (plot.taught_path_m.empty())
    return engine::InvalidArgument("the taught path is empty");
  const int plot_w_px = plot.width_px - kLeftPx - kRightPx;
  const int plot_h_px = plot.height_px - kTopPx - kBottomPx;
  const View view = FitView(plot, plot_w_px, plot_h_px);

  cv::Mat image(plot.height_px, plot.width_px, CV_8UC3, kWhite);
  DrawAxes(image, view, plot_w_px, plot_h_px);
  cv::Mat area = image(cv::Rect(kLeftPx, kTopPx, plot_w_px, plot_h_px));
  // Data is drawn in full-image coordinates, clipped to the plot area by
  // drawing into a view of it offset by the margins.
  View local = view;
  local.origin_x_px -= kLeftPx;
  local.origin_y_px -= kTopPx;
  for (const Eigen::Vector2d& l : plot.landmarks_m)
    cv::circle(area, local.ToPx(l), 1, kLandmark, cv::FILLED);
  DrawPath(area, local, plot.taught_path_m, kTaught, 2);
  for (size_t i = 0; i < plot.series.size(); ++i) {
    const cv::Scalar& colour = kSeriesColours[i % kSeriesColours.size()];
    DrawPath(area, local, plot.series[i].path_m, colour, 1);
    for (const Eigen::Vector2d& v : plot.series[i].viewframes_m)
      cv::circle(area, local.ToPx(v), 3, colour, 1, cv::LINE_AA);
    if (!plot.series[i].path_m.empty()) {  // where this run started
      cv::circle(area, local.ToPx(plot.series[i].path_m.front()), 5, colour,
                 cv::FILLED, cv::LINE_AA);
    }
  }
  for (const Eigen::Vector2d& v : plot.taught_viewframes_m)
    DrawAsterisk(area, local.ToPx(v), 4, kTaughtViewframe);
  // The start of the taught path: a filled triangle.
  const cv::Point s = local.ToPx(plot.taught_path_m.front());
  const std::vector<cv::Point> triangle = {
      {s.x, s.y - 8}, {s.x - 7, s.y + 5}, {s.x + 7, s.y + 5}};
  cv::fillConvexPoly(area, triangle, kTaught, cv::LINE_AA);

  std::vector<LegendEntry> legend = {
      {"taught path", kTaught, Marker::kLine},
      {"taught viewframes", kTaughtViewframe, Marker::kAsterisk},
  };
  if (!plot.landmarks_m.empty())
    legend.push_back({"world landmarks", kLandmark, Marker::kDot});
  for (size_t i = 0; i < plot.series.size(); ++i) {
    legend.push_back({plot.series[i].label,
                      kSeriesColours[i % kSeriesColours.size()],
                      Marker::kLine});
  }
  std::vector<cv::Point> drawn_px;
  const auto add_drawn = [&](const std::vector<Eigen::Vector2d>& points_m) {
    for (const Eigen::Vector2d& p : points_m) drawn_px.push_back(view.ToPx(p));
  };
  add_drawn(plot.taught_path_m);
  for (const RoutePlotSeries& series : plot.series) add_drawn(series.path_m);
  DrawLegend(image, legend, cv::Rect(kLeftPx, kTopPx, plot_w_px, plot_h_px),
             drawn_px);
  cv::putText(image, plot.title, {kLeftPx, kTopPx - 14},
              cv::FONT_HERSHEY_SIMPLEX, 0.6, kBlack, 1, cv::LINE_AA);

  return image;
}

}  // namespace

engine::Result<std::vector<uint8_t>> EncodeRoutePlotPng(const RoutePlot& plot) {
  engine::Result<cv::Mat> image = DrawRoutePlot(plot);
  if (!image) return image.error();
  std::vector<uint8_t> png;
  bool encoded = false;
  try {
    encoded = cv::imencode(".png", *image, png);
  } catch (const cv::Exception& e) {
    return engine::Internal(std::string("cannot encode the plot as PNG: ") +
                            e.what());
  }
  if (!encoded) return engine::Internal("cannot encode the plot as PNG");
  return png;
}

engine::Status WriteRoutePlot(const RoutePlot& plot, const std::string& path) {
  engine::Result<cv::Mat> drawn = DrawRoutePlot(plot);
  if (!drawn) return drawn.error();
  const cv::Mat& image = *drawn;
  bool written = false;
  try {
    written = cv::imwrite(path, image);
  } catch (const cv::Exception& e) {
    return engine::Unavailable("cannot write plot " + path + ": " + e.what());
  }
  if (!written) return engine::Unavailable("cannot write plot " + path);
  return engine::OkStatus();
}

}  // namespace ltnav::drivers
