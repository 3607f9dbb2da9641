#include "drivers/camera/image_source.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <system_error>
#include <thread>

#include "engine/common/validate.h"

namespace ltnav::drivers {
namespace {

namespace fs = std::filesystem;
using engine::Duration;
using engine::Result;
using engine::Status;

bool IsImageFile(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  for (const char* known :
       {".png", ".jpg", ".jpeg", ".bmp", ".pgm", ".ppm", ".tif", ".tiff"}) {
    if (ext == known) return true;
  }
  return false;
}

bool IsDigits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) {
    return std::isdigit(c);
  });
}

}  // namespace

Status ReplaySource::Options::Validate() const {
  if (path.empty())
    return engine::InvalidArgument("path must not be empty", "/path");
  return engine::RequireInRange("rate_hz", rate_hz,
                                engine::OpenClosed(0.0, 1000.0));
}

Result<std::unique_ptr<ReplaySource>> ReplaySource::Open(const Options& options,
                                                         const Clock& clock) {
  if (Status s = options.Validate(); !s) return s.error();
  std::error_code ec;
  if (!fs::exists(options.path, ec)) {
    return engine::NotFound("replay path " + options.path + " does not exist");
  }
  std::unique_ptr<ReplaySource> source(new ReplaySource(options, clock));
  if (fs::is_directory(options.path, ec)) {
    for (const fs::directory_entry& e :
         fs::directory_iterator(options.path, ec)) {
      if (e.is_regular_file(ec) && IsImageFile(e.path())) {
        source->files_.push_back(e.path().string());
      }
    }
    std::sort(source->files_.begin(), source->files_.end());
    if (source->files_.empty()) {
      return engine::InvalidArgument("folder " + options.path +
                                     " holds no image file");
    }
    return source;
  }
  if (!source->video_.open(options.path) || !source->video_.isOpened()) {
    return engine::InvalidArgument(options.path + " is not a readable video");
  }
  return source;
}

Result<cv::Mat> ReplaySource::ReadFrame() {
  if (!files_.empty()) {
    if (next_file_ == files_.size()) {
      if (!options_.loop) return engine::Unavailable("replay ended");
      next_file_ = 0;
    }
    const std::string& file = files_[next_file_++];
    cv::Mat image = cv::imread(file, cv::IMREAD_UNCHANGED);
    if (image.empty() || image.depth() != CV_8U ||
        (image.channels() != 1 && image.channels() != 3)) {
      return engine::Unavailable("cannot read " + file +
                                 " as an 8-bit grey or BGR image");
    }
    return image;
  }
  cv::Mat frame;
  if (!video_.read(frame) || frame.empty()) {
    if (!options_.loop) return engine::Unavailable("replay ended");
    video_.set(cv::CAP_PROP_POS_FRAMES, 0);
    if (!video_.read(frame) || frame.empty()) {
      return engine::Unavailable("video " + options_.path +
                                 " cannot be re-read");
    }
  }
  return frame;
}

Result<CameraImage> ReplaySource::Grab(Duration timeout) {
  if (!started_) {
    start_ = clock_.Now();
    started_ = true;
  }
  const engine::Timestamp due =
      start_ + engine::FromSeconds(frames_served_ / options_.rate_hz);
  if (options_.paced) {
    const Duration wait = due - clock_.Now();
    if (wait > timeout) {
      if (timeout > Duration::zero()) std::this_thread::sleep_for(timeout);
      return engine::Error{engine::ErrorCode::kDeadlineExceeded,
                           "next replay frame is not due within the timeout",
                           {}};
    }
    if (wait > Duration::zero()) std::this_thread::sleep_for(wait);
  }
  Result<cv::Mat> frame = ReadFrame();
  if (!frame) return frame.error();
  ++frames_served_;
  return CameraImage{due, std::move(frame).value()};
}

Status CaptureSource::Options::Validate() const {
  if (device.empty()) {
    return engine::InvalidArgument("device must not be empty", "/device");
  }
  if (Status s = engine::RequirePositive("rate_hz", rate_hz); !s) return s;
  if (reconnect_period < Duration::zero()) {
    return engine::InvalidArgument("reconnect_period must not be negative",
                                   "/reconnect_period");
  }
  return engine::OkStatus();
}

Result<std::unique_ptr<CaptureSource>> CaptureSource::Create(
    const Options& options, const Clock& clock) {
  if (Status s = options.Validate(); !s) return s.error();
  return std::unique_ptr<CaptureSource>(new CaptureSource(options, clock));
}

bool CaptureSource::Connect() {
  capture_.release();
  has_attempted_ = true;
  last_attempt_ = clock_.Now();
  // Name the backend: letting OpenCV probe them all also runs gphoto2's USB
  // camera autodetection on every attempt, which is slow (~0.5 s) and leaks
  // (found by LeakSanitizer in the reconnect test).
  const bool opened =
      IsDigits(options_.device)
          ? capture_.open(std::stoi(options_.device), cv::CAP_V4L2)
          : capture_.open(options_.device, cv::CAP_FFMPEG);
  if (!opened || !capture_.isOpened()) return false;
  ++connections_;
  return true;
}

Result<CameraImage> CaptureSource::Grab(Duration /*timeout*/) {
  // The device's own read blocks; OpenCV offers no portable bound on it, so
  // the timeout is left to the device (V4L2 and FFmpeg time out on their own).
  if (!capture_.isOpened()) {
    if (has_attempted_ &&
        clock_.Now() - last_attempt_ < options_.reconnect_period) {
      return engine::Unavailable("camera " + options_.device +
                                 " disconnected, waiting to reconnect");
    }
    if (!Connect()) {
      return engine::Unavailable("cannot open camera " + options_.device);
    }
  }
  cv::Mat frame;
  if (capture_.read(frame) && !frame.empty()) {
    return CameraImage{clock_.Now(), std::move(frame)};
  }
  // The stream dropped: reconnect now, then no more often than the period.
  if (Connect() && capture_.read(frame) && !frame.empty()) {
    return CameraImage{clock_.Now(), std::move(frame)};
  }
  capture_.release();
  return engine::Unavailable("camera " + options_.device +
                             " stopped delivering");
}

}  // namespace ltnav::drivers
