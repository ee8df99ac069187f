// snvc-synth: synthetic stereo driving scenes in the KITTI object layout, and pictures of labelled frames.
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "draw.hpp"
#include "generator.hpp"
#include "sequence.hpp"
#include "snvc/error.hpp"

namespace {

const char* kUsage =
    "snvc-synth: synthetic stereo driving scenes with exact 3D car labels, in the KITTI object layout\n"
    "\n"
    "usage:\n"
    "  snvc-synth --out DIR --frames N [--seed S] [--split-val FRACTION] [options]\n"
    "  snvc-synth --out DIR --sequences N --frames-per-sequence F [--seed S] [options]\n"
    "  snvc-synth draw --data DIR/training --frame ID --out PICTURE.png [--lidar]\n"
    "\n"
    "generate (writes DIR/training/{image_2,image_3,label_2,calib,velodyne}, "
    "DIR/ImageSets/{train,val,trainval}.txt,\n"
    "DIR/synth_info.txt); frame i depends only on the seed and i, never on N or --jobs:\n"
    "  --out DIR            output folder (created; refuses an existing DIR/training unless --force)\n"
    "  --frames N           number of frames, 1..1000000\n"
    "  --seed S             random seed, a non-negative integer (default 0)\n"
    "  --split-val F        fraction of the frames listed in val.txt, 0..1 (default 0.5, like KITTI's "
    "split);\n"
    "                       the others are in train.txt\n"
    "  --aa K               antialiasing: K x K samples per pixel, 1..4 (default 2)\n"
    "  --jobs J             frames generated in parallel, 1..64 (default 1)\n"
    "  --png-level L        PNG compression level 0..9 (default 6)\n"
    "  --no-lidar           do not write velodyne/\n"
    "  --depth              also write depth_2/NNNNNN.png: the left view's depth, 16-bit, metres * 256, 0 = no\n"
    "                       single surface in the pixel (KITTI depth convention; depth supervision for M)\n"
    "  --force              overwrite frames in an existing DIR/training\n"
    "  --sequences N        instead of single frames: N sequences, 1..10000, in the KITTI tracking layout\n"
    "                       (DIR/training/{image_02,image_03,velodyne}/SSSS/NNNNNN.*, label_02/SSSS.txt with track\n"
    "                       ids, calib/SSSS.txt, evaluate_tracking.seqmap.training; ImageSets/*.txt list sequence\n"
    "                       ids): 10 Hz, the ego car and the other cars driving along the road; needs\n"
    "  --frames-per-sequence F   frames of each sequence, 1..10000 (instead of --frames); --split-val splits the\n"
    "                       sequences; sequence q depends only on the seed, q and F, never on N or --jobs\n"
    "  --quiet              no progress output\n"
    "\n"
    "draw (a picture of a left image with its labels: 3D boxes coloured by occlusion level 0 green, 1 "
    "yellow,\n"
    "2 orange, 3 red; 2D boxes cyan; DontCare grey; --lidar adds the LiDAR points coloured by depth):\n"
    "  --data DIR           a KITTI split folder (with image_2, calib, label_2 [, velodyne])\n"
    "  --frame ID           frame number (000007 or 7)\n"
    "  --out FILE.png       picture to write\n"
    "\n"
    "Exit status: 0 on success, 2 on bad arguments, 1 on other errors.\n";

struct ArgError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

long long parse_int(const std::string& opt, const std::string& v, long long lo, long long hi) {
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || errno != 0 || x < lo || x > hi)
    throw ArgError(opt + " needs an integer in " + std::to_string(lo) + ".." + std::to_string(hi) +
                   ", got '" + v + "'");
  return x;
}

double parse_double(const std::string& opt, const std::string& v, double lo, double hi) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !(x >= lo && x <= hi))
    throw ArgError(opt + " needs a number in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                   "], got '" + v + "'");
  return x;
}

int run_draw(const std::vector<std::string>& a) {
  std::string data, out;
  int frame = -1;
  bool lidar = false;
  for (size_t i = 0; i < a.size(); ++i) {
    auto value = [&]() -> std::string {
      if (i + 1 >= a.size()) throw ArgError(a[i] + " needs a value");
      return a[++i];
    };
    if (a[i] == "--data")
      data = value();
    else if (a[i] == "--frame")
      frame = static_cast<int>(parse_int("--frame", value(), 0, 999999));
    else if (a[i] == "--out")
      out = value();
    else if (a[i] == "--lidar")
      lidar = true;
    else
      throw ArgError("unknown option for draw: '" + a[i] + "'");
  }
  if (data.empty() || out.empty() || frame < 0) throw ArgError("draw needs --data, --frame and --out");
  const cv::Mat img = snvc::synth::draw_frame(data, frame, lidar);
  if (!cv::imwrite(out, img)) throw snvc::Error("cannot write " + out);
  std::printf("wrote %s\n", out.c_str());
  return 0;
}

int run_generate(const std::vector<std::string>& a, const std::string& cmdline) {
  snvc::synth::DatasetOptions opt;
  opt.command_line = cmdline;
  bool quiet = false, have_frames = false;
  int sequences = 0, frames_per_sequence = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    auto value = [&]() -> std::string {
      if (i + 1 >= a.size()) throw ArgError(a[i] + " needs a value");
      return a[++i];
    };
    const std::string& o = a[i];
    if (o == "--out")
      opt.out = value();
    else if (o == "--frames")
      opt.frames = static_cast<int>(parse_int(o, value(), 1, 1000000)), have_frames = true;
    else if (o == "--seed")
      opt.seed = static_cast<uint64_t>(parse_int(o, value(), 0, 9223372036854775807LL));
    else if (o == "--split-val")
      opt.val_fraction = parse_double(o, value(), 0.0, 1.0);
    else if (o == "--aa")
      opt.frame.supersample = static_cast<int>(parse_int(o, value(), 1, 4));
    else if (o == "--jobs")
      opt.jobs = static_cast<int>(parse_int(o, value(), 1, 64));
    else if (o == "--png-level")
      opt.png_level = static_cast<int>(parse_int(o, value(), 0, 9));
    else if (o == "--no-lidar")
      opt.frame.lidar = false;
    else if (o == "--depth")
      opt.frame.depth = true;
    else if (o == "--force")
      opt.force = true;
    else if (o == "--quiet")
      quiet = true;
    else if (o == "--sequences")
      sequences = static_cast<int>(parse_int(o, value(), 1, 10000));
    else if (o == "--frames-per-sequence")
      frames_per_sequence = static_cast<int>(parse_int(o, value(), 1, 10000));
    else
      throw ArgError("unknown option '" + o + "' (see --help)");
  }
  if (opt.out.empty()) throw ArgError("--out DIR is required (see --help)");
  if ((sequences > 0) != (frames_per_sequence > 0))
    throw ArgError("--sequences and --frames-per-sequence go together (see --help)");
  if (sequences > 0 && have_frames) throw ArgError("--frames is for single frames; sequences take --frames-per-sequence");
  if (sequences > 0 && opt.frame.depth) throw ArgError("--depth is not written for sequences");
  if (sequences == 0 && !have_frames) throw ArgError("--frames N (or --sequences N --frames-per-sequence F) is required (see --help)");
  const auto t0 = std::chrono::steady_clock::now();
  double last = -1;
  auto report = [&](int done, int total) {
    if (quiet) return;
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (done < total && el - last < 2.0) return;
    last = el;
    const double eta = el / done * (total - done);
    std::fprintf(stderr, "snvc-synth: %d/%d frames, %.2f s/frame, elapsed %.0f s, ETA %.0f s\n", done, total,
                 el / done, el, eta);
  };
  if (sequences > 0) {
    snvc::synth::SequenceOptions so;
    static_cast<snvc::synth::DatasetOptions&>(so) = opt;
    so.sequences = sequences, so.frames = frames_per_sequence;
    snvc::synth::generate_sequences(so, report);
  } else {
    snvc::synth::generate_dataset(opt, report);
  }
  const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!quiet && sequences > 0)
    std::fprintf(stderr, "snvc-synth: wrote %d sequences of %d frames to %s in %.1f s\n", sequences,
                 frames_per_sequence, opt.out.c_str(), el);
  else if (!quiet)
    std::fprintf(stderr, "snvc-synth: wrote %d frames to %s in %.1f s\n", opt.frames, opt.out.c_str(), el);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  std::string cmdline = "snvc-synth";
  for (auto& s : args) cmdline += " " + s;
  for (auto& s : args)
    if (s == "-h" || s == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    }
  try {
    if (args.empty()) throw ArgError("no arguments");
    if (args[0] == "draw") return run_draw(std::vector<std::string>(args.begin() + 1, args.end()));
    return run_generate(args, cmdline);
  } catch (const ArgError& e) {
    std::fprintf(stderr,
                 "snvc-synth: %s\nusage: snvc-synth --out DIR --frames N [--seed S] [--split-val F] (--help "
                 "for all)\n",
                 e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "snvc-synth: error: %s\n", e.what());
    return 1;
  }
}
