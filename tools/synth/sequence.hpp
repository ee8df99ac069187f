// Synthetic stereo sequences in the KITTI tracking layout (snvc-synth --sequences N --frames-per-sequence F):
//   DIR/training/image_02/SSSS/NNNNNN.png, image_03/SSSS/NNNNNN.png   left / right colour images, 10 Hz
//   DIR/training/label_02/SSSS.txt                                     every frame's objects with track ids
//   DIR/training/calib/SSSS.txt                                        one calibration per sequence
//   DIR/training/velodyne/SSSS/NNNNNN.bin                              LiDAR (unless --no-lidar)
//   DIR/ImageSets/{train,val,trainval}.txt                             sequence ids (SSSS)
//   DIR/training/evaluate_tracking.seqmap.training                     "SSSS empty 000000 FFFFFF" per sequence
//   DIR/synth_info.txt
// A sequence's world is sampled once (scene.hpp, sample_world); the ego car and the other cars then move along the
// road, each frame re-rendered from where everything is (the frame renderer, labels and LiDAR of generator.hpp).
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "generator.hpp"
#include "scene.hpp"
#include "snvc/kitti/tracking.hpp"

namespace snvc::synth {

constexpr double kFrameSeconds = 0.1;  // 10 Hz, KITTI's frame rate
// Metres the world must reach beyond a single frame's for a sequence of `frames` frames (the ego car drives at
// most 14 m/s and cars ahead of it up to 15 m/s * 1.2).
double sequence_reach(int frames);

// The traffic rule of simulate().
constexpr double kMinGap = 2.0;   // metres to the vehicle ahead in the lane, bumper to bumper
constexpr double kHeadway = 1.0;  // seconds: speed <= (gap - kMinGap) / kHeadway
constexpr double kAccel = 2.5;    // m/s^2
constexpr double kBrake = 4.0;    // m/s^2, exceeded only when the gap demands it
constexpr double kEgoHalfLength = 2.8, kEgoHalfWidth = 1.1;  // the ego car around its camera (scene.cpp's footprint)

// Where the ego car (its camera) and every car are along the road in each frame: road coordinate v, metres.
struct Trajectories {
  std::vector<double> ego_v;                // [frame]
  std::vector<std::vector<double>> car_v;   // [frame][car]
  std::vector<std::vector<double>> car_speed;  // [frame][car], m/s (0 for parked cars)
};

// Moves everything for `frames` frames. Moving cars (and the ego car) keep their lane and their heading, vary
// their desired speed slowly (a bounded random walk, +-20 %), accelerate at most kAccel, brake at kBrake or harder
// when they must, and never come closer than kMinGap to the vehicle ahead in their lane (any vehicle whose extent
// across the road overlaps theirs): their speed is at most (gap - kMinGap) / kHeadway. Deterministic given the
// world and `seed`.
Trajectories simulate(const World& w, int frames, uint64_t seed);

// The scene of one frame: the world moved into that frame's camera frame (the ego car moves along the road, so a
// translation), each car at its own position, its label rounded to 2 decimals and its mesh moved with it.
Scene scene_at(const World& w, const Trajectories& tr, int frame);

// Sequence q of a dataset made with `seed` and `frames` frames per sequence: its world and its motion, exactly as
// generate_sequences makes them.
struct SequencePlan {
  World world;
  Trajectories traj;
};
SequencePlan plan_sequence(uint64_t seed, int q, int frames);

// A rendered frame's labels as tracking rows of frame t: track id = the car's index (DontCare: -1), truncation as a
// level (kitti::truncation_level).
std::vector<kitti::TrackedObject> tracking_rows(const Frame& f, int t);

// DatasetOptions' fields, `frames` counting the frames of each sequence (--frames-per-sequence).
struct SequenceOptions : DatasetOptions {
  int sequences = 0;
};

// Generates the sequences; progress(done, total) counts frames, called from one thread at a time.
void generate_sequences(const SequenceOptions& opt, const std::function<void(int, int)>& progress);

}  // namespace snvc::synth
