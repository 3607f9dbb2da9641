#pragma once

// The observation record: a file of camera frames, each with its ground
// truth, that teach/repeat and vision replay without the simulator. Binary,
// little-endian; the layout is in drivers/sim/README.md ("Observation record
// format"). Bearings and descriptors round-trip bit for bit.

#include <cstdint>
#include <fstream>
#include <string>

#include "drivers/sim/omni_camera.h"
#include "engine/common/observation.h"
#include "engine/common/result.h"

namespace ltnav::drivers::sim {

struct RecordingHeader {
  std::string world;       // world name
  uint64_t seed = 0;       // run seed
  std::string teach_path;  // path the operator drove, "" for manual
  double rate_hz = 0.0;    // camera rate
};

struct RecordedFrame {
  engine::Observation observation;  // what the engine may consume
  FrameTruth truth;                 // for scoring only
};

// Writes a record. Thread-compatible; movable, not copyable.
class RecordingWriter {
 public:
  // Creates (truncates) `path` and writes the header. kUnavailable when the
  // file cannot be created.
  static engine::Result<RecordingWriter> Create(const std::string& path,
                                                const RecordingHeader& header);

  // `truth.landmarks` must be parallel to `observation.landmarks` (a bug
  // otherwise). kUnavailable on a write error.
  engine::Status Write(const engine::Observation& observation,
                       const FrameTruth& truth);
  // Flushes and closes; kUnavailable when the data did not reach the file.
  engine::Status Close();

  int64_t frames_written() const { return frames_; }

 private:
  RecordingWriter(std::ofstream out, std::string path)
      : out_(std::move(out)), path_(std::move(path)) {}

  std::ofstream out_;
  std::string path_;
  std::string buffer_;
  int64_t frames_ = 0;
};

// Reads a record front to back. Thread-compatible; movable.
class RecordingReader {
 public:
  // kNotFound when `path` cannot be opened; kInvalidArgument when it is not a
  // record of a known version.
  static engine::Result<RecordingReader> Open(const std::string& path);

  const RecordingHeader& header() const { return header_; }

  // Reads the next frame into `frame`: true when read, false at the end of
  // the file; kInvalidArgument naming the frame when the file is truncated
  // or corrupt.
  engine::Result<bool> Next(RecordedFrame& frame);

 private:
  RecordingReader(std::ifstream in, std::string path)
      : in_(std::move(in)), path_(std::move(path)) {}

  std::ifstream in_;
  std::string path_;
  RecordingHeader header_;
  int64_t frames_ = 0;
};

}  // namespace ltnav::drivers::sim
