#include "drivers/sim/descriptor_model.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "drivers/sim/pure_pursuit.h"
#include "drivers/sim/random.h"
#include "drivers/sim/sim_drivers.h"
#include "engine/common/validate.h"

namespace ltnav::drivers::sim {
namespace {

constexpr uint64_t kFamilyStream = 0x66616d696c79;  // "family"
constexpr int kBits = 512;
// Long enough for any shipped teach path at its speed.
constexpr double kMeasureLimitS = 900.0;

// A moving object's landmarks have no generator: key them apart.
int64_t GeneratorKey(const WorldLandmark& l) {
  return l.generator >= 0 ? l.generator : (int64_t{1} << 32) + l.moving_object;
}

}  // namespace

DescriptorModel CalibratedDescriptorModel() {
  DescriptorModel m;
  m.families.family_size = 3.0;
  m.families.member_flip = 0.066;
  m.families.bit_bias = 0.2;
  m.descriptor_noise = 0.025;
  m.descriptor_noise_shape = 2;
  m.scale_flip_per_octave = 0.03;
  m.blur_flip_per_px = 0.02;
  return m;
}

World WithDescriptorFamilies(const World& world,
                             const DescriptorFamilies& families) {
  World out = world;
  if (!(families.family_size > 0.0)) return out;
  std::map<int64_t, int64_t> members;
  for (const WorldLandmark& l : out.landmarks) ++members[GeneratorKey(l)];
  for (WorldLandmark& l : out.landmarks) {
    const int64_t g = GeneratorKey(l);
    const uint64_t count = static_cast<uint64_t>(std::max<int64_t>(
        1,
        std::llround(static_cast<double>(members[g]) / families.family_size)));
    const uint64_t generator_key =
        Mix64(world.seed ^ Mix64(kFamilyStream ^ static_cast<uint64_t>(g)));
    const uint64_t family = static_cast<uint64_t>(
        HashUniform(generator_key, static_cast<uint64_t>(l.id)) *
        static_cast<double>(count));
    Random base(generator_key, family);
    l.look_key = Mix64(generator_key ^ Mix64(family)) | 1;
    for (int bit = 0; bit < kBits; ++bit) {
      const bool mostly_one = HashUniform(kFamilyStream, bit) < 0.5;
      const double p_one =
          mostly_one ? 1.0 - families.bit_bias : families.bit_bias;
      const uint8_t mask = static_cast<uint8_t>(1u << (bit % 8));
      uint8_t& byte = l.descriptor.bytes[static_cast<size_t>(bit / 8)];
      byte = base.Bernoulli(p_one) ? (byte | mask)
                                   : static_cast<uint8_t>(byte & ~mask);
    }
    const uint64_t member_key = Mix64(generator_key ^ 0x6d656d626572ULL);
    for (int bit = 0; bit < kBits; ++bit) {
      const uint64_t b =
          (static_cast<uint64_t>(l.id) << 10) | static_cast<uint64_t>(bit);
      if (HashUniform(member_key, b) < families.member_flip) {
        l.descriptor.bytes[static_cast<size_t>(bit / 8)] ^=
            static_cast<uint8_t>(1u << (bit % 8));
      }
    }
  }
  return out;
}

OmniCameraOptions WithDescriptorModel(const OmniCameraOptions& camera,
                                      const DescriptorModel& model) {
  OmniCameraOptions o = camera;
  o.descriptor_noise = model.descriptor_noise;
  o.descriptor_noise_shape = model.descriptor_noise_shape;
  o.scale_flip_per_octave = model.scale_flip_per_octave;
  o.blur_flip_per_px = model.blur_flip_per_px;
  return o;
}

int Percentile(std::vector<int> bits, double q) {
  if (bits.empty()) return -1;
  std::sort(bits.begin(), bits.end());
  const double rank =
      std::ceil(std::clamp(q, 0.0, 1.0) * static_cast<double>(bits.size()));
  const size_t i = static_cast<size_t>(std::max(1.0, rank)) - 1;
  return bits[std::min(i, bits.size() - 1)];
}

engine::Result<MatchDistances> MeasureSimMatches(
    const World& world, const SimulatorOptions& options, uint64_t seed,
    int frame_gap, const engine::MatchOptions& match) {
  if (engine::Status s = engine::RequireAtLeast("frame_gap", frame_gap, 1); !s)
    return s.error();
  if (engine::Status s = match.Validate(); !s) return s.error();
  if (engine::Status s = options.Validate(); !s) return s.error();
  engine::Result<const TeachPath*> path = world.FindTeachPath("");
  if (!path) return path.error();
  Simulator simulator(world, options, seed);
  SimCamera camera(simulator);
  SimBase base(simulator);
  PurePursuitOperator op(**path, PurePursuitOptions{});
  std::vector<std::pair<engine::Observation, FrameTruth>> frames;
  const engine::Duration limit = engine::FromSeconds(kMeasureLimitS);
  while (!op.done() && simulator.now().time_since_epoch() < limit) {
    engine::Result<engine::Observation> o =
        camera.Next(std::chrono::seconds(1));
    if (!o) return o.error();
    frames.emplace_back(std::move(o).value(), camera.last_truth());
    if (engine::Status s =
            base.Send(op.Command(simulator.robot().world_from_body()));
        !s) {
      return s.error();
    }
  }
  MatchDistances out;
  for (size_t k = 0; k + static_cast<size_t>(frame_gap) < frames.size();
       k += static_cast<size_t>(frame_gap)) {
    const auto& [a, ta] = frames[k];
    const auto& [b, tb] = frames[k + static_cast<size_t>(frame_gap)];
    for (const engine::DescriptorMatch& m :
         engine::MatchLandmarks(a.landmarks, b.landmarks, match)) {
      const int32_t ia =
          ta.landmarks[static_cast<size_t>(m.reference_index)].landmark_id;
      const int32_t ib =
          tb.landmarks[static_cast<size_t>(m.current_index)].landmark_id;
      if (ia >= 0 && ia == ib) {
        out.true_bits.push_back(m.distance_bits);
      } else {
        out.false_bits.push_back(m.distance_bits);
        // A detection that carries another's look (the camera's repeated
        // texture outliers) matches at a true match's distance by design.
        const bool look_alike =
            ta.landmarks[static_cast<size_t>(m.reference_index)]
                    .descriptor_id != ia ||
            tb.landmarks[static_cast<size_t>(m.current_index)].descriptor_id !=
                ib;
        if (!look_alike) out.false_distinct_bits.push_back(m.distance_bits);
      }
    }
    ++out.frame_pairs;
  }
  return out;
}

}  // namespace ltnav::drivers::sim
