// snvc-synth --sequences: the traffic simulation (gaps, speeds, no two cars ever intersect), the frames' scenes
// (labels rounded, meshes moving with their labels, the world moving with the ego car), and the KITTI tracking
// layout the CLI writes (parsed back with snvc::kitti's tracking reader; independent of the sequence count and jobs).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <set>

#include "common.hpp"
#include "generator.hpp"
#include "scene.hpp"
#include "sequence.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/kitti/tracking.hpp"

using namespace snvc::synth;
using namespace synth_test;

namespace {

constexpr int kWorlds = 40, kFrames = 100;

struct Simulated {
  World world;
  Trajectories traj;
};

const std::vector<Simulated>& simulated() {
  static const std::vector<Simulated> v = [] {
    std::vector<Simulated> out;
    for (int q = 0; q < kWorlds; ++q) {
      Simulated s;
      s.world = sample_world(17, q, sequence_reach(kFrames));
      s.traj = simulate(s.world, kFrames, 1000 + static_cast<uint64_t>(q));
      out.push_back(std::move(s));
    }
    return out;
  }();
  return v;
}

bool is_2_decimals(double v) { return std::fabs(v * 100 - std::round(v * 100)) < 1e-6; }

}  // namespace

// The lane rule holds in every frame of 40 worlds x 100 frames: speeds within [0, 1.2 x desired], acceleration at
// most kAccel, parked cars still, and no two cars (nor a car and the ego car) ever intersect in bird's-eye view.
TEST(SynthSequence, TrafficKeepsItsGapsAndNothingCollides) {
  long moving = 0, checked_pairs = 0, speed_changes = 0;
  for (const auto& s : simulated()) {
    const auto& tr = s.traj;
    ASSERT_EQ(tr.car_v.size(), static_cast<size_t>(kFrames));
    const size_t n = s.world.scene.cars.size();
    for (size_t i = 0; i < n; ++i) {
      const CarMotion& m = s.world.motion[i];
      if (m.dir == 0) {
        for (int t = 0; t < kFrames; ++t) EXPECT_EQ(tr.car_v[static_cast<size_t>(t)][i], m.v0);
        continue;
      }
      ++moving;
      for (int t = 1; t < kFrames; ++t) {
        const double sp = tr.car_speed[static_cast<size_t>(t)][i], prev = tr.car_speed[static_cast<size_t>(t - 1)][i];
        EXPECT_GE(sp, 0.0);
        EXPECT_LE(sp, m.speed * 1.2 + 1e-9);
        EXPECT_LE(sp - prev, kAccel * kFrameSeconds + 1e-9);
        EXPECT_NEAR(tr.car_v[static_cast<size_t>(t)][i] - tr.car_v[static_cast<size_t>(t - 1)][i],
                    m.dir * sp * kFrameSeconds, 1e-9);
        speed_changes += std::fabs(sp - prev) > 1e-6;
      }
    }
    // Every frame's labels: pairwise free of overlap, and none overlaps the ego car around the camera.
    for (int t = 0; t < kFrames; t += 3) {
      const Scene sc = scene_at(s.world, s.traj, t);
      Car ego;
      ego.h = 1.5, ego.w = 2 * kEgoHalfWidth, ego.l = 2 * kEgoHalfLength, ego.x = 0, ego.z = 0;
      ego.ry = -3.14159265358979323846 / 2;
      for (size_t i = 0; i < n; ++i) {
        EXPECT_FALSE(bev_overlap(sc.cars[i], ego)) << "world " << &s - &simulated()[0] << " frame " << t << " car " << i;
        for (size_t j = i + 1; j < n; ++j, ++checked_pairs)
          EXPECT_FALSE(bev_overlap(sc.cars[i], sc.cars[j]))
              << "world " << &s - &simulated()[0] << " frame " << t << " cars " << i << ", " << j;
      }
    }
  }
  EXPECT_GT(moving, 4 * kWorlds);      // lanes are not empty
  EXPECT_GT(speed_changes, moving * 20);  // and speeds vary
  EXPECT_GT(checked_pairs, 10000);
}

// A frame's scene is the world moved: labels on KITTI's 2 decimals, each car's mesh moved exactly with its label,
// every static object by the ego car's displacement along the road, frame 0 the world itself.
TEST(SynthSequence, FramesMoveMeshesWithTheirLabelsAndTheWorldWithTheEgoCar) {
  const Simulated& s = simulated()[3];
  const Scene& w = s.world.scene;
  const Scene f0 = scene_at(s.world, s.traj, 0);
  ASSERT_EQ(f0.tris.size(), w.tris.size());
  for (size_t k = 0; k < w.tris.size(); k += 97)
    for (int v = 0; v < 3; ++v) EXPECT_EQ(f0.tris[k].p[v], w.tris[k].p[v]);
  const int t = kFrames - 1;
  const Scene ft = scene_at(s.world, s.traj, t);
  const double ev = s.traj.ego_v[static_cast<size_t>(t)];
  const Eigen::Vector3f T(static_cast<float>(ev * std::sin(w.road.yaw)), 0.f, static_cast<float>(ev * std::cos(w.road.yaw)));
  for (size_t o = 0; o < w.objs.size(); ++o) {
    const Obj& a = w.objs[o];
    EXPECT_EQ(ft.objs[o].tri_begin, a.tri_begin);
    Eigen::Vector3f expect = -T;
    if (a.kind == Kind::Car) {
      const Car& c0 = w.cars[static_cast<size_t>(a.car)];
      const Car& c1 = ft.cars[static_cast<size_t>(a.car)];
      EXPECT_TRUE(is_2_decimals(c1.x) && is_2_decimals(c1.z)) << c1.x << " " << c1.z;
      EXPECT_EQ(c1.y, c0.y);
      EXPECT_EQ(c1.ry, c0.ry);
      expect = Eigen::Vector3f(static_cast<float>(c1.x - c0.x), 0.f, static_cast<float>(c1.z - c0.z));
    }
    for (int k = a.tri_begin; k < a.tri_end; k += 7)
      EXPECT_LT((ft.tris[static_cast<size_t>(k)].p[0] - w.tris[static_cast<size_t>(k)].p[0] - expect).norm(), 1e-3f);
  }
  EXPECT_GT(ev, 0.0) << "world 3's ego car should drive (its desired speed " << s.world.ego_speed << ")";
}

// Cars come and go: over the 40 worlds some cars are out of the camera's view in frame 0 and in it later, and
// some the other way round (view: in front of the camera, within KITTI's horizontal field of view, up to 70 m).
TEST(SynthSequence, CarsEnterAndLeaveTheView) {
  int enter = 0, leave = 0;
  for (const auto& s : simulated()) {
    const Scene a = scene_at(s.world, s.traj, 0), b = scene_at(s.world, s.traj, kFrames - 1);
    auto in_view = [](const Car& c) { return c.z > 2 && c.z < 70 && std::fabs(c.x) < c.z * 0.86; };
    for (size_t i = 0; i < a.cars.size(); ++i) {
      enter += !in_view(a.cars[i]) && in_view(b.cars[i]);
      leave += in_view(a.cars[i]) && !in_view(b.cars[i]);
    }
  }
  EXPECT_GT(enter, 10);
  EXPECT_GT(leave, 10);
}

// The CLI's tracking layout: the files parse with snvc::kitti; a track keeps its size; the labels' 2D boxes are
// the projections of their 3D boxes; sequence 0000 is the same bytes whether 1 or 2 sequences are written, with 1
// or 2 jobs; the ImageSets and the seqmap list the sequences.
TEST(SynthSequence, TrackingLayoutParsesAndDoesNotDependOnCountOrJobs) {
  const std::string exe = SNVC_SYNTH_EXE;
  const fs::path a = temp_dir("seq_a"), b = temp_dir("seq_b");
  const std::string common = " --frames-per-sequence 4 --seed 5 --aa 1 --png-level 1 --quiet";
  ASSERT_EQ(run(exe + " --out " + a.string() + " --sequences 2 --jobs 1" + common), 0);
  ASSERT_EQ(run(exe + " --out " + b.string() + " --sequences 1 --jobs 2 --no-lidar" + common), 0);
  for (int f = 0; f < 4; ++f) {
    const std::string id = "0000/00000" + std::to_string(f);
    for (const char* sub : {"image_02", "image_03"})
      EXPECT_EQ(slurp(a / "training" / sub / (id + ".png")), slurp(b / "training" / sub / (id + ".png"))) << id;
    EXPECT_TRUE(fs::exists(a / "training" / "velodyne" / (id + ".bin")));
    EXPECT_FALSE(fs::exists(b / "training" / "velodyne"));
  }
  EXPECT_EQ(slurp(a / "training" / "label_02" / "0000.txt"), slurp(b / "training" / "label_02" / "0000.txt"));
  EXPECT_EQ(slurp(a / "training" / "calib" / "0000.txt"), slurp(b / "training" / "calib" / "0000.txt"));
  EXPECT_NE(slurp(a / "training" / "label_02" / "0000.txt"), slurp(a / "training" / "label_02" / "0001.txt"));
  EXPECT_EQ(slurp(a / "training" / "evaluate_tracking.seqmap.training"), "0000 empty 000000 000004\n0001 empty 000000 000004\n");
  EXPECT_EQ(slurp(a / "ImageSets" / "trainval.txt"), "0000\n0001\n");
  EXPECT_EQ(slurp(a / "ImageSets" / "train.txt").size() + slurp(a / "ImageSets" / "val.txt").size(), 10u);

  const auto calib = snvc::kitti::read_calib_file((a / "training" / "calib" / "0000.txt").string());
  const auto rows = snvc::kitti::read_tracking_file((a / "training" / "label_02" / "0000.txt").string());
  std::map<int, std::array<double, 3>> size_of;
  std::set<int> frames_seen;
  int cars = 0;
  for (const auto& r : rows) {
    frames_seen.insert(r.frame);
    const auto& o = r.object;
    if (o.type == "DontCare") {
      EXPECT_EQ(r.track_id, -1);
      continue;
    }
    ++cars;
    EXPECT_EQ(o.type, "Car");
    EXPECT_GE(r.track_id, 0);
    EXPECT_TRUE(o.truncated == 0 || o.truncated == 1 || o.truncated == 2) << o.truncated;
    const std::array<double, 3> hwl{o.h, o.w, o.l};
    if (size_of.count(r.track_id)) {
      EXPECT_EQ(size_of[r.track_id], hwl) << "track " << r.track_id;
    }
    size_of[r.track_id] = hwl;
    std::array<double, 4> box{};
    ASSERT_TRUE(project_box(calib.P[2], box_corners(o.h, o.w, o.l, o.x, o.y, o.z, o.ry), 1242, 375, box));
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(box[static_cast<size_t>(k)], o.box2d[static_cast<size_t>(k)], 1e-5);
  }
  EXPECT_EQ(frames_seen, (std::set<int>{0, 1, 2, 3}));
  EXPECT_GE(cars, 4);  // a car in every frame on average, so the checks above ran
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(SynthSequence, BadArgumentsFailClearly) {
  const std::string exe = SNVC_SYNTH_EXE;
  const fs::path d = temp_dir("seq_bad");
  int rc = 0;
  std::string out = run_output(exe + " --out " + d.string() + " --sequences 2", rc);
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("--sequences and --frames-per-sequence go together"), std::string::npos) << out;
  out = run_output(exe + " --out " + d.string() + " --sequences 2 --frames-per-sequence 3 --frames 5", rc);
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("--frames is for single frames"), std::string::npos) << out;
  out = run_output(exe + " --out " + d.string() + " --sequences 1 --frames-per-sequence 3 --depth", rc);
  EXPECT_EQ(rc, 2);
  out = run_output(exe + " --out " + d.string() + " --sequences 0 --frames-per-sequence 3", rc);
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("--sequences needs an integer in 1..10000"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(d));
}

// The bundled sample sequence (tests/data/sample_sequence/README.md): frames 0 and 19 regenerated in-process match
// the committed labels exactly and the images within the renderer's cross-machine tolerance (as SynthSample).
TEST(SynthSequence, BundledSampleIsWhatTheDocumentedCommandGenerates) {
  const fs::path t = fs::path(SNVC_SOURCE_DIR) / "tests" / "data" / "sample_sequence" / "training";
  const auto rows = snvc::kitti::read_tracking_file((t / "label_02" / "0000.txt").string());
  const SequencePlan p = plan_sequence(1, 0, 20);
  FrameOptions fo;
  fo.lidar = false;
  for (int frame : {0, 19}) {
    const Frame f = render_frame(scene_at(p.world, p.traj, frame), fo);
    std::vector<std::string> want, have;
    for (const auto& r : tracking_rows(f, frame)) want.push_back(snvc::kitti::format_tracking_line(r));
    for (const auto& r : rows)
      if (r.frame == frame) have.push_back(snvc::kitti::format_tracking_line(r));
    EXPECT_EQ(have, want) << "sample out of date (frame " << frame << ")";
    char name[16];
    std::snprintf(name, sizeof name, "%06d.png", frame);
    for (const auto& [sub, img] : {std::pair<const char*, const cv::Mat*>{"image_02", &f.left.image},
                                   {"image_03", &f.right.image}}) {
      const cv::Mat file = cv::imread((t / sub / "0000" / name).string());
      ASSERT_FALSE(file.empty()) << sub << "/" << name;
      EXPECT_LE(cv::norm(file, *img, cv::NORM_L1) / static_cast<double>(file.total() * 3), 0.5)
          << "sample out of date (" << sub << "/" << name << ")";
    }
  }
  std::set<int> tracks;
  for (const auto& r : rows)
    if (r.track_id >= 0) tracks.insert(r.track_id);
  EXPECT_GE(tracks.size(), 5u);  // enough tracks for the tracking tests and the demo
}
