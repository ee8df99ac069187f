#include "generator.hpp"

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "lidar.hpp"
#include "rng.hpp"
#include "snvc/error.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/geometry/angles.hpp"

namespace snvc::synth {

namespace fs = std::filesystem;
using Eigen::Vector3d;

namespace {

std::string id6(int i) {
  char b[16];
  std::snprintf(b, sizeof b, "%06d", i);
  return b;
}

void write_file_atomically(const fs::path& p, const void* data, size_t n) {
  const fs::path tmp = p.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) throw Error("cannot write " + tmp.string());
    f.write(static_cast<const char*>(data), static_cast<std::streamsize>(n));
    if (!f) throw Error("write failed: " + tmp.string());
  }
  fs::rename(tmp, p);
}

void write_png(const fs::path& p, const cv::Mat& img, int level) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", img, buf, {cv::IMWRITE_PNG_COMPRESSION, level}))
    throw Error("PNG encoding failed: " + p.string());
  write_file_atomically(p, buf.data(), buf.size());
}

}  // namespace

int occlusion_level(double vf) { return vf >= 0.95 ? 0 : vf >= 0.6 ? 1 : vf >= 0.2 ? 2 : 3; }

bool project_box(const Eigen::Matrix<double, 3, 4>& P, const std::vector<Vector3d>& c, int W, int H,
                 std::array<double, 4>& box, bool clip) {
  static const int edges[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6},
                                   {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
  const double near = 0.1;
  std::vector<Eigen::Vector3d> q;
  for (const auto& p : c) q.push_back(P.leftCols<3>() * p + P.col(3));
  double x0 = 1e30, y0 = 1e30, x1 = -1e30, y1 = -1e30;
  auto add = [&](const Eigen::Vector3d& h) {
    x0 = std::min(x0, h.x() / h.z());
    x1 = std::max(x1, h.x() / h.z());
    y0 = std::min(y0, h.y() / h.z());
    y1 = std::max(y1, h.y() / h.z());
  };
  bool any = false;
  for (const auto& h : q)
    if (h.z() >= near) add(h), any = true;
  for (auto& e : edges) {
    const auto &a = q[static_cast<size_t>(e[0])], &b = q[static_cast<size_t>(e[1])];
    if ((a.z() >= near) != (b.z() >= near)) add(a + (b - a) * ((near - a.z()) / (b.z() - a.z())));
  }
  if (!any) return false;
  if (clip) {
    x0 = std::clamp(x0, 0.0, W - 1.0), x1 = std::clamp(x1, 0.0, W - 1.0);
    y0 = std::clamp(y0, 0.0, H - 1.0), y1 = std::clamp(y1, 0.0, H - 1.0);
  }
  box = {x0, y0, x1, y1};
  return true;
}

Frame generate_frame(uint64_t seed, int frame, const FrameOptions& opt) {
  return render_frame(sample_scene(seed, frame), opt);
}

Frame render_frame(Scene scene, const FrameOptions& opt) {
  if (opt.supersample < 1 || opt.supersample > 4) throw Error("supersampling must be 1..4");
  Frame f;
  f.scene = std::move(scene);
  const Scene& s = f.scene;
  const int W = s.width, H = s.height;
  const auto& P2 = s.calib.P[2];
  f.left = render(s, P2, opt.supersample);
  if (opt.right) f.right = render(s, s.calib.P[3], opt.supersample);

  // Visibility counts at pixel centres: the full scene, and every car alone on an extended canvas.
  const Camera cam1 = make_camera(P2, W, H, 1);
  static thread_local VisBuffer vb;
  rasterize(s.tris, cam1, vb);
  std::vector<long> visible(s.objs.size(), 0);
  for (int t : vb.tri)
    if (t >= 0) ++visible[static_cast<size_t>(s.tris[static_cast<size_t>(t)].obj)];
  const Camera camx = make_camera(P2, W, H, 1, W, H);
  static thread_local std::vector<int> stamp;
  stamp.assign(static_cast<size_t>(camx.width) * camx.height, -1);
  std::vector<kitti::Object> cars, dontcare;
  std::vector<int> cars_of, dontcare_of;  // the car index of each
  for (size_t ci = 0; ci < s.cars.size(); ++ci) {
    const Car& car = s.cars[ci];
    const Obj& ob = s.objs[static_cast<size_t>(car.obj)];
    CarVisibility v;
    v.car = static_cast<int>(ci);
    for_each_covered(s.tris, camx, ob.tri_begin, ob.tri_end, [&](int x, int y) {
      int& st = stamp[static_cast<size_t>(y) * camx.width + x];
      if (st == static_cast<int>(ci)) return;
      st = static_cast<int>(ci);
      ++v.total_px;
      if (x >= W && x < 2 * W && y >= H && y < 2 * H) ++v.inside_px;
    });
    v.visible_px = visible[static_cast<size_t>(car.obj)];
    v.truncation = v.total_px > 0 ? 1.0 - static_cast<double>(v.inside_px) / v.total_px : 1.0;
    v.visible_fraction = v.inside_px > 0 ? static_cast<double>(v.visible_px) / v.inside_px : 0.0;
    const bool in_front =
        project_box(P2, box_corners(car.h, car.w, car.l, car.x, car.y, car.z, car.ry), W, H, v.box);
    if (v.inside_px > 0 && in_front) {
      v.labelled = true;
      kitti::Object o;
      o.box2d = v.box;
      const double bh = v.box[3] - v.box[1];
      v.dont_care =
          v.visible_px < kMinVisiblePx || v.visible_fraction < kMinVisibleFraction || bh < kMinBoxHeight;
      if (v.dont_care) {
        o.type = "DontCare";
        o.truncated = -1;
        o.occluded = -1;
        o.alpha = -10;
        o.h = o.w = o.l = -1;
        o.x = o.y = o.z = -1000;
        o.ry = -10;
        dontcare.push_back(o);
        dontcare_of.push_back(static_cast<int>(ci));
      } else {
        o.type = "Car";
        o.truncated = std::round(v.truncation * 100) / 100;
        o.occluded = occlusion_level(v.visible_fraction);
        o.alpha = geometry::alpha_of(car.x, car.z, car.ry);
        o.h = car.h, o.w = car.w, o.l = car.l;
        o.x = car.x, o.y = car.y, o.z = car.z;
        o.ry = car.ry;
        cars.push_back(o);
        cars_of.push_back(static_cast<int>(ci));
      }
    }
    f.vis.push_back(v);
  }
  std::vector<size_t> order(cars.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return cars[a].z < cars[b].z; });
  for (size_t i : order) {
    f.labels.push_back(cars[i]);
    f.label_car.push_back(cars_of[i]);
  }
  f.labels.insert(f.labels.end(), dontcare.begin(), dontcare.end());
  f.label_car.insert(f.label_car.end(), dontcare_of.begin(), dontcare_of.end());
  if (opt.lidar) {
    f.velo = cast_lidar(s);
    f.has_lidar = true;
  }
  return f;
}

cv::Mat depth_png(const cv::Mat& depth) {
  cv::Mat out(depth.rows, depth.cols, CV_16U);
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      const double z = depth.at<float>(y, x);
      out.at<uint16_t>(y, x) = z > 0 ? static_cast<uint16_t>(std::min(65535.0, std::round(z * 256.0))) : 0;
    }
  return out;
}

void write_frame(const std::string& training_dir, int frame, const Frame& f, int png_level, bool depth) {
  const fs::path root(training_dir);
  const std::string id = id6(frame);
  write_png(root / "image_2" / (id + ".png"), f.left.image, png_level);
  if (!f.right.image.empty()) write_png(root / "image_3" / (id + ".png"), f.right.image, png_level);
  kitti::write_calib_file((root / "calib" / (id + ".txt")).string(), f.scene.calib);
  kitti::write_label_file((root / "label_2" / (id + ".txt")).string(), f.labels);
  if (f.has_lidar)
    write_file_atomically(root / "velodyne" / (id + ".bin"), f.velo.data(), f.velo.size() * sizeof(float));
  if (depth) write_png(root / "depth_2" / (id + ".png"), depth_png(f.left.depth), png_level);
}

void write_frame_files(const Frame& f, const std::string& left, const std::string& right, const std::string& velo,
                       int png_level) {
  if (!left.empty()) write_png(left, f.left.image, png_level);
  if (!right.empty() && !f.right.image.empty()) write_png(right, f.right.image, png_level);
  if (!velo.empty() && f.has_lidar) write_file_atomically(velo, f.velo.data(), f.velo.size() * sizeof(float));
}

void split_ids(int frames, uint64_t seed, double val_fraction, std::vector<int>& train,
               std::vector<int>& val) {
  if (!(val_fraction >= 0.0 && val_fraction <= 1.0)) throw Error("the val fraction must be in [0, 1]");
  std::vector<int> ids(static_cast<size_t>(frames));
  for (int i = 0; i < frames; ++i) ids[static_cast<size_t>(i)] = i;
  Rng r(seed ^ 0x5A17u);
  for (int i = frames - 1; i > 0; --i)
    std::swap(ids[static_cast<size_t>(i)], ids[static_cast<size_t>(r.integer(0, i))]);
  const int nv = static_cast<int>(std::lround(frames * val_fraction));
  val.assign(ids.begin(), ids.begin() + nv);
  train.assign(ids.begin() + nv, ids.end());
  std::sort(val.begin(), val.end());
  std::sort(train.begin(), train.end());
}

void generate_dataset(const DatasetOptions& opt, const std::function<void(int, int)>& progress) {
  if (opt.frames < 1) throw Error("--frames must be at least 1");
  const fs::path out(opt.out), training = out / "training";
  if (fs::exists(training) && !opt.force)
    throw Error(training.string() + " already exists (use --force to overwrite the frames in it)");
  for (const char* d : {"image_2", "image_3", "label_2", "calib", "velodyne", "depth_2"}) {
    if (!opt.frame.right && std::string(d) == "image_3") continue;
    if (!opt.frame.lidar && std::string(d) == "velodyne") continue;
    if (!opt.frame.depth && std::string(d) == "depth_2") continue;
    fs::create_directories(training / d);
  }
  fs::create_directories(out / "ImageSets");
  std::vector<int> train, val;
  split_ids(opt.frames, opt.seed, opt.val_fraction, train, val);
  auto write_list = [&](const std::string& name, const std::vector<int>& ids) {
    std::string t;
    for (int i : ids) t += id6(i) + "\n";
    write_file_atomically(out / "ImageSets" / name, t.data(), t.size());
  };
  std::vector<int> all(static_cast<size_t>(opt.frames));
  for (int i = 0; i < opt.frames; ++i) all[static_cast<size_t>(i)] = i;
  write_list("train.txt", train);
  write_list("val.txt", val);
  write_list("trainval.txt", all);
  {
    std::string info = "snvc-synth synthetic KITTI-layout dataset\ncommand: " + opt.command_line +
                       "\nseed: " + std::to_string(opt.seed) + "\nframes: " + std::to_string(opt.frames) +
                       "\nsupersample: " + std::to_string(opt.frame.supersample) +
                       "\nval_fraction: " + std::to_string(opt.val_fraction) + "\n";
    write_file_atomically(out / "synth_info.txt", info.data(), info.size());
  }
  int done = 0;
  parallel_jobs(
      opt.frames, opt.jobs,
      [&](int i) { write_frame(training.string(), i, generate_frame(opt.seed, i, opt.frame), opt.png_level, opt.frame.depth); },
      [&](int) {
        if (progress) progress(++done, opt.frames);
      },
      [](int i) { return "frame " + id6(i); });
}

void parallel_jobs(int total, int jobs, const std::function<void(int)>& work, const std::function<void(int)>& after,
                   const std::function<std::string(int)>& name) {
  std::atomic<int> next{0};
  std::mutex mu;
  std::string error;
  auto worker = [&]() {
    for (;;) {
      const int i = next.fetch_add(1);
      if (i >= total) return;
      try {
        work(i);
        std::lock_guard<std::mutex> lk(mu);
        after(i);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lk(mu);
        if (error.empty()) error = name(i) + ": " + e.what();
        next.store(total);
        return;
      }
    }
  };
  const int n = std::max(1, std::min(jobs, total));
  std::vector<std::thread> th;
  for (int j = 1; j < n; ++j) th.emplace_back(worker);
  worker();
  for (auto& t : th) t.join();
  if (!error.empty()) throw Error(error);
}

}  // namespace snvc::synth
