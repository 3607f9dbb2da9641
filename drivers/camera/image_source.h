#pragma once

// Camera image sources behind the vision front-end: an image
// folder or a video file replayed at a given rate, and an OpenCV capture
// device (V4L2 index or URL) that reconnects when the stream drops. OpenCV
// is allowed here (camera driver); only the drivers' image folders (camera/,
// vision_tools/) and the tests include this header.

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

#include "drivers/clock.h"
#include "engine/common/result.h"
#include "engine/common/time.h"

namespace ltnav::drivers {

struct CameraImage {
  engine::Timestamp stamp;  // capture (or replay) time, from the source's Clock
  cv::Mat image;            // 8-bit grey or BGR
};

// Robot-loop only: one thread calls Grab().
class ImageSource {
 public:
  virtual ~ImageSource() = default;
  // Blocks at most `timeout` for the next image. kDeadlineExceeded when none
  // came in time, kUnavailable when the source failed or ended.
  virtual engine::Result<CameraImage> Grab(engine::Duration timeout) = 0;
  virtual double rate_hz() const = 0;
};

// Replays the images of a folder (file names in lexicographic order; .png,
// .jpg, .jpeg, .bmp, .pgm, .ppm, .tif, .tiff) or the frames of a video file.
// Frame k is stamped start + k / rate_hz, start being the clock's time at
// the first Grab(). With `paced` set, Grab() waits (up to its timeout) until
// the clock reaches a frame's stamp; unpaced replay runs as fast as it is
// read, with the same stamps. The clock is not owned and must outlive the
// source.
class ReplaySource final : public ImageSource {
 public:
  struct Options {
    std::string path{};    // folder or video file
    double rate_hz = 5.0;  // paper §VI
    bool loop = false;     // start again after the last frame
    bool paced = true;
    engine::Status Validate() const;
  };

  // kNotFound when the path does not exist, kInvalidArgument when a folder
  // holds no image or a file is not a readable video.
  static engine::Result<std::unique_ptr<ReplaySource>> Open(
      const Options& options, const Clock& clock);

  engine::Result<CameraImage> Grab(engine::Duration timeout) override;
  double rate_hz() const override { return options_.rate_hz; }
  size_t frame_count() const { return files_.empty() ? 0 : files_.size(); }

 private:
  ReplaySource(const Options& options, const Clock& clock)
      : options_(options), clock_(clock) {}
  engine::Result<cv::Mat> ReadFrame();

  Options options_;
  const Clock& clock_;
  std::vector<std::string> files_;  // empty for a video
  cv::VideoCapture video_;
  size_t next_file_ = 0;
  int64_t frames_served_ = 0;
  bool started_ = false;
  engine::Timestamp start_;
};

// An OpenCV capture device: a V4L2 index ("0", "/dev/video0") or a URL /
// pipeline OpenCV can open. When a read fails the device is released and
// reopened, at most once per reconnect_period, until it delivers again;
// meanwhile Grab() returns kUnavailable (retry may help). Frames are
// stamped with the clock's time when read. The clock is not owned.
class CaptureSource final : public ImageSource {
 public:
  struct Options {
    std::string device{};  // index or URL
    double rate_hz = 5.0;  // nominal; the device sets the real rate
    engine::Duration reconnect_period = std::chrono::seconds(1);
    engine::Status Validate() const;
  };

  // Does not fail when the device is absent: the first Grab() connects.
  static engine::Result<std::unique_ptr<CaptureSource>> Create(
      const Options& options, const Clock& clock);

  engine::Result<CameraImage> Grab(engine::Duration timeout) override;
  double rate_hz() const override { return options_.rate_hz; }
  // Successful (re)connections so far, the first one included.
  int connections() const { return connections_; }

 private:
  CaptureSource(const Options& options, const Clock& clock)
      : options_(options), clock_(clock) {}
  bool Connect();

  Options options_;
  const Clock& clock_;
  cv::VideoCapture capture_;
  bool has_attempted_ = false;
  engine::Timestamp last_attempt_;
  int connections_ = 0;
};

}  // namespace ltnav::drivers
