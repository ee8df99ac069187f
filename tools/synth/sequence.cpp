#include "sequence.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "rng.hpp"
#include "snvc/error.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/kitti/tracking.hpp"
#include "snvc/util/file_io.hpp"

namespace snvc::synth {

namespace fs = std::filesystem;
using Eigen::Vector3f;

namespace {


double round2(double v) { return std::round(v * 100.0) / 100.0; }

std::string id_n(int i, int digits) {
  char b[16];
  std::snprintf(b, sizeof b, "%0*d", digits, i);
  return b;
}

// Road coordinates (u lateral, v along) -> camera frame (x, z) of frame 0 (scene.cpp's SceneSampler::world).
void world0(const Road& r, double u, double v, double& x, double& z) {
  const double c = std::cos(r.yaw), s = std::sin(r.yaw);
  x = r.x0 + u * c + v * s;
  z = -u * s + v * c;
}

struct Vehicle {
  double u = 0, half_along = 0, half_across = 0;
  int dir = 0;  // +1, -1, 0 (parked)
  double desired = 0, factor = 1, v = 0, speed = 0;
};

void write_stereo(const fs::path& training, const std::string& seq, const std::string& id, const Frame& f,
                  int png_level) {
  const std::string name = id + ".png";
  write_frame_files(f, (training / "image_02" / seq / name).string(), (training / "image_03" / seq / name).string(),
                    (training / "velodyne" / seq / (id + ".bin")).string(), png_level);
}

}  // namespace

double sequence_reach(int frames) { return 14.0 * kFrameSeconds * std::max(0, frames - 1) + 10.0; }

Trajectories simulate(const World& w, int frames, uint64_t seed) {
  const Scene& s = w.scene;
  const double rel0 = s.road.yaw - 3.14159265358979323846 / 2;  // ry of a car heading along the road
  std::vector<Vehicle> veh;
  for (size_t i = 0; i < s.cars.size(); ++i) {
    const Car& c = s.cars[i];
    const CarMotion& m = w.motion[i];
    const double rel = c.ry - rel0;  // heading relative to the road
    Vehicle v;
    v.u = m.u;
    v.half_along = std::fabs(std::cos(rel)) * c.l / 2 + std::fabs(std::sin(rel)) * c.w / 2;
    v.half_across = std::fabs(std::sin(rel)) * c.l / 2 + std::fabs(std::cos(rel)) * c.w / 2;
    v.dir = m.dir;
    v.desired = m.speed;
    v.v = m.v0;
    veh.push_back(v);
  }
  Vehicle ego;
  ego.u = w.ego_u;
  ego.half_along = kEgoHalfLength, ego.half_across = kEgoHalfWidth;
  ego.dir = w.ego_speed > 0 ? 1 : 0;
  ego.desired = w.ego_speed;
  veh.push_back(ego);
  const size_t n = veh.size();
  Rng rng(mix64(seed) ^ 0x7e11c1e5ull);

  // The largest speed vehicle i may have: bounded by the gap to the nearest vehicle ahead in its lane.
  auto safe_speed = [&](size_t i) {
    double gap = 1e9;
    for (size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      if (std::fabs(veh[i].u - veh[j].u) >= veh[i].half_across + veh[j].half_across + 0.3) continue;
      const double ahead = (veh[j].v - veh[i].v) * veh[i].dir;
      if (ahead <= 0) continue;
      gap = std::min(gap, ahead - veh[i].half_along - veh[j].half_along);
    }
    return std::max(0.0, (gap - kMinGap) / kHeadway);
  };
  Trajectories tr;
  auto record = [&] {
    tr.ego_v.push_back(veh[n - 1].v);
    std::vector<double> pos(n - 1), sp(n - 1);
    for (size_t i = 0; i + 1 < n; ++i) pos[i] = veh[i].v, sp[i] = veh[i].speed;
    tr.car_v.push_back(pos);
    tr.car_speed.push_back(sp);
  };
  for (size_t i = 0; i < n; ++i)
    if (veh[i].dir != 0) veh[i].speed = std::min(veh[i].desired, safe_speed(i));
  record();
  const double dt = kFrameSeconds;
  for (int t = 1; t < frames; ++t) {
    std::vector<double> next(n, 0.0);
    for (size_t i = 0; i < n; ++i) {
      Vehicle& v = veh[i];
      if (v.dir == 0) continue;
      v.factor = std::clamp(v.factor + rng.normal(0, 0.02), 0.8, 1.2);
      const double safe = safe_speed(i);
      double sp = std::min({v.speed + kAccel * dt, v.desired * v.factor, safe});
      sp = std::max(sp, std::min(v.speed - kBrake * dt, safe));
      next[i] = std::max(0.0, sp);
    }
    for (size_t i = 0; i < n; ++i) {
      veh[i].speed = next[i];
      veh[i].v += veh[i].dir * next[i] * dt;
    }
    record();
  }
  return tr;
}

Scene scene_at(const World& w, const Trajectories& tr, int frame) {
  Scene s = w.scene;
  const Road& r = s.road;
  const double ev = tr.ego_v[static_cast<size_t>(frame)];
  const Vector3f T(static_cast<float>(ev * std::sin(r.yaw)), 0.f, static_cast<float>(ev * std::cos(r.yaw)));
  std::vector<Vector3f> car_off(s.cars.size());
  for (size_t i = 0; i < s.cars.size(); ++i) {
    Car& c = s.cars[i];
    double x = 0, z = 0;
    world0(r, w.motion[i].u, tr.car_v[static_cast<size_t>(frame)][i], x, z);
    const double nx = round2(x - ev * std::sin(r.yaw)), nz = round2(z - ev * std::cos(r.yaw));
    car_off[i] = Vector3f(static_cast<float>(nx - c.x), 0.f, static_cast<float>(nz - c.z));
    c.x = nx, c.z = nz;
  }
  for (Obj& o : s.objs) {
    const Vector3f off = o.kind == Kind::Car ? car_off[static_cast<size_t>(o.car)] : Vector3f(-T);
    for (int k = o.tri_begin; k < o.tri_end; ++k)
      for (auto& p : s.tris[static_cast<size_t>(k)].p) p += off;
    o.lo += off, o.hi += off;
  }
  for (Caster& k : s.casters) {
    const Vector3f off = k.car >= 0 ? car_off[static_cast<size_t>(k.car)] : Vector3f(-T);
    k.c += off.cast<double>();
    k.lo_x += off.x(), k.hi_x += off.x();
    k.lo_z += off.z(), k.hi_z += off.z();
  }
  return s;
}

SequencePlan plan_sequence(uint64_t seed, int q, int frames) {
  SequencePlan p;
  p.world = sample_world(seed, q, sequence_reach(frames));
  p.traj = simulate(p.world, frames, mix64(seed) ^ mix64(static_cast<uint64_t>(q) + 99));
  return p;
}

std::vector<kitti::TrackedObject> tracking_rows(const Frame& f, int t) {
  std::vector<kitti::TrackedObject> r;
  for (size_t k = 0; k < f.labels.size(); ++k) {
    kitti::TrackedObject o;
    o.frame = t;
    o.object = f.labels[k];
    const bool dc = o.object.type == "DontCare";
    o.track_id = dc ? -1 : f.label_car[k];
    if (!dc) o.object.truncated = kitti::truncation_level(o.object.truncated);
    r.push_back(o);
  }
  return r;
}

void generate_sequences(const SequenceOptions& opt, const std::function<void(int, int)>& progress) {
  if (opt.sequences < 1) throw Error("--sequences must be at least 1");
  if (opt.frames < 1) throw Error("--frames-per-sequence must be at least 1");
  if (opt.frame.depth) throw Error("--depth is not written for sequences");
  const fs::path out(opt.out), training = out / "training";
  if (fs::exists(training) && !opt.force)
    throw Error(training.string() + " already exists (use --force to overwrite the sequences in it)");
  std::vector<std::string> seq_ids;
  for (int q = 0; q < opt.sequences; ++q) seq_ids.push_back(id_n(q, 4));
  fs::create_directories(training / "label_02");
  fs::create_directories(training / "calib");
  for (const auto& q : seq_ids) {
    fs::create_directories(training / "image_02" / q);
    if (opt.frame.right) fs::create_directories(training / "image_03" / q);
    if (opt.frame.lidar) fs::create_directories(training / "velodyne" / q);
  }
  fs::create_directories(out / "ImageSets");
  std::vector<int> train, val;
  split_ids(opt.sequences, opt.seed, opt.val_fraction, train, val);
  auto write_list = [&](const std::string& name, const std::vector<int>& ids) {
    std::string t;
    for (int i : ids) t += seq_ids[static_cast<size_t>(i)] + "\n";
    util::write_atomically((out / "ImageSets" / name).string(), t);
  };
  std::vector<int> all(static_cast<size_t>(opt.sequences));
  for (int i = 0; i < opt.sequences; ++i) all[static_cast<size_t>(i)] = i;
  write_list("train.txt", train);
  write_list("val.txt", val);
  write_list("trainval.txt", all);
  {
    // The KITTI tracking devkit's and TrackEval's list of sequences (sequence, "empty", first frame, frame count),
    // beside label_02/ where TrackEval's Kitti2DBox looks for it (its GT_FOLDER is DIR/training).
    std::string seqmap;
    for (const auto& q : seq_ids) seqmap += q + " empty 000000 " + id_n(opt.frames, 6) + "\n";
    util::write_atomically((training / "evaluate_tracking.seqmap.training").string(), seqmap);
    const std::string info = "snvc-synth synthetic KITTI-tracking-layout sequences\ncommand: " + opt.command_line +
                             "\nseed: " + std::to_string(opt.seed) + "\nsequences: " + std::to_string(opt.sequences) +
                             "\nframes_per_sequence: " + std::to_string(opt.frames) +
                             "\nframe_rate_hz: 10\nsupersample: " + std::to_string(opt.frame.supersample) +
                             "\nval_fraction: " + std::to_string(opt.val_fraction) + "\n";
    util::write_atomically((out / "synth_info.txt").string(), info);
  }
  // Worlds and their motion first (cheap), then every frame of every sequence from one pool of workers.
  std::vector<World> worlds;
  std::vector<Trajectories> trajs;
  for (int q = 0; q < opt.sequences; ++q) {
    SequencePlan p = plan_sequence(opt.seed, q, opt.frames);
    worlds.push_back(std::move(p.world));
    trajs.push_back(std::move(p.traj));
    kitti::write_calib_file((training / "calib" / (seq_ids[static_cast<size_t>(q)] + ".txt")).string(),
                            worlds.back().scene.calib);
  }
  std::vector<std::vector<std::vector<kitti::TrackedObject>>> rows(
      static_cast<size_t>(opt.sequences), std::vector<std::vector<kitti::TrackedObject>>(static_cast<size_t>(opt.frames)));
  std::vector<int> left(static_cast<size_t>(opt.sequences), opt.frames);
  const int total = opt.sequences * opt.frames;
  int done = 0;
  parallel_jobs(
      total, opt.jobs,
      [&](int job) {  // each job fills its own slot of `rows`
        const size_t q = static_cast<size_t>(job / opt.frames), t = static_cast<size_t>(job % opt.frames);
        const Frame f = render_frame(scene_at(worlds[q], trajs[q], static_cast<int>(t)), opt.frame);
        write_stereo(training, seq_ids[q], id_n(static_cast<int>(t), 6), f, opt.png_level);
        rows[q][t] = tracking_rows(f, static_cast<int>(t));
      },
      [&](int job) {  // a sequence's labels once all its frames are done
        const size_t q = static_cast<size_t>(job / opt.frames);
        if (--left[q] == 0) {
          std::vector<kitti::TrackedObject> all_rows;
          for (auto& fr : rows[q]) all_rows.insert(all_rows.end(), fr.begin(), fr.end());
          kitti::write_tracking_file((training / "label_02" / (seq_ids[q] + ".txt")).string(), all_rows);
          rows[q].clear();
        }
        if (progress) progress(++done, total);
      },
      [&](int job) {
        return "sequence " + seq_ids[static_cast<size_t>(job / opt.frames)] + " frame " + id_n(job % opt.frames, 6);
      });
}

}  // namespace snvc::synth
