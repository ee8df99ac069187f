// snvc track end to end on the bundled sequence: with the ground truth as the detector (no network: the pipeline,
// its outputs and its error discipline), and with the shipped M and V-A on its first frames.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "common/cli_run.hpp"
#include "snvc/eval/tracking_eval.hpp"
#include "snvc/kitti/label.hpp"
#include "snvc/kitti/tracking.hpp"

namespace fs = std::filesystem;

namespace {

const std::string kSeq = std::string(SNVC_SOURCE_DIR) + "/tests/data/sample_sequence/training";

using test::CliRun;
CliRun run(const std::string& args, const fs::path& log) { return test::run_snvc("track " + args, log); }
fs::path fresh_dir(const std::string& name) { return test::fresh_dir("track", name); }

// The ground truth's cars of every frame as detections (score 0.9): DIR/0000/NNNNNN.txt; with jitter_m, each box
// moved by +-jitter_m in x, the sign alternating over the boxes and every 5 frames (a detector's lateral noise).
void write_gt_detections(const fs::path& dir, double jitter_m = 0) {
  std::map<int, std::vector<snvc::kitti::Object>> by_frame;
  for (int f = 0; f < 20; ++f) by_frame[f];
  for (const auto& r : snvc::kitti::read_tracking_file(kSeq + "/label_02/0000.txt"))
    if (r.object.type == "Car") {
      auto o = r.object;
      o.truncated = 0;  // the object format's truncation is a fraction
      o.score = 0.9;
      by_frame[r.frame].push_back(o);
    }
  fs::create_directories(dir / "0000");
  char name[32];
  for (auto& [f, objs] : by_frame) {
    for (size_t i = 0; i < objs.size(); ++i) objs[i].x += (f / 5 + i) % 2 ? -jitter_m : jitter_m;
    std::snprintf(name, sizeof name, "%06d.txt", f);
    snvc::kitti::write_label_file((dir / "0000" / name).string(), objs);
  }
}

snvc::eval::TrackingResult score(const fs::path& out) {
  snvc::eval::TrackingSequence s;
  s.name = "0000", s.frames = 20;
  s.gt = snvc::kitti::read_tracking_file(kSeq + "/label_02/0000.txt");
  s.tracker = snvc::kitti::read_tracking_file((out / "0000.txt").string());
  return snvc::eval::evaluate_tracking({s}, snvc::eval::TrackSimilarity::kBox3d);
}

}  // namespace

TEST(TrackCli, GroundTruthDetectionsGiveTracksTheEvaluatorScores) {
  const fs::path d = fresh_dir("gt");
  write_gt_detections(d / "det");
  const CliRun r = run("--data '" + kSeq + "' --out '" + (d / "out").string() + "' --detections '" +
                           (d / "det").string() + "' --refine none --key-every 1",
                       d / "log.txt");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("tracked 1 sequence, 20 frames"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("20 key frames (detections read"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("0 V-A proposals"), std::string::npos) << r.output;
  const auto m = score(d / "out");
  // The default noise model is M's (metres of depth error at 40 m): with exact boxes the filter lags a little, so
  // not every 3D overlap reaches 0.5; the identities stay.
  EXPECT_EQ(m.idsw, 0);
  EXPECT_GT(m.hota, 0.5) << m.hota;
  EXPECT_GT(m.mota, 0.6) << m.mota;
  for (const auto& e : fs::directory_iterator(d / "out")) EXPECT_EQ(e.path().filename(), "0000.txt");
  // Every fifth frame, motion only: fewer rows (young tracks coast only once they have a velocity).
  const CliRun r5 = run("--data '" + kSeq + "' --out '" + (d / "out5").string() + "' --detections '" +
                            (d / "det").string() + "' --refine none --key-every 5",
                        d / "log5.txt");
  ASSERT_EQ(r5.code, 0) << r5.output;
  EXPECT_NE(r5.output.find("4 key frames"), std::string::npos) << r5.output;
  EXPECT_LT(snvc::kitti::read_tracking_file((d / "out5" / "0000.txt").string()).size(),
            snvc::kitti::read_tracking_file((d / "out" / "0000.txt").string()).size());
}

TEST(TrackCli, ShippedNetworksOnTheFirstFrames) {
  const fs::path d = fresh_dir("nets");
  const CliRun r = run("--data '" + kSeq + "' --out '" + (d / "out").string() + "' --max-frames 3 --key-every 2 --refine va " +
                           "--detections-out '" + (d / "det").string() + "'",
                       d / "log.txt");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("3 frames"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("2 key frames (M"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find(" 0 V-A proposals"), std::string::npos) << r.output;  // frame 1: V-A on the tracks
  // M's boxes of the key frames 0 and 2, nothing for frame 1.
  EXPECT_TRUE(fs::exists(d / "det" / "0000" / "000000.txt"));
  EXPECT_FALSE(fs::exists(d / "det" / "0000" / "000001.txt"));
  EXPECT_TRUE(fs::exists(d / "det" / "0000" / "000002.txt"));
  const auto rows = snvc::kitti::read_tracking_file((d / "out" / "0000.txt").string());
  ASSERT_FALSE(rows.empty());
  std::map<int, int> per_frame;
  for (const auto& row : rows) {
    EXPECT_LE(row.frame, 2);
    EXPECT_GE(row.track_id, 0);
    ++per_frame[row.frame];
  }
  EXPECT_EQ(per_frame.size(), 3u);  // V-A kept tracks on the frame between the key frames
}

// Stereo alignment between key frames, from the ground truth's boxes of the key frames: each live track's predicted
// box is aligned on the frames between; the tracks score higher than with motion alone, and the summary counts
// alignment proposals.
TEST(TrackCli, StereoAlignmentFollowsTheTracksBetweenKeyFrames) {
  const fs::path d = fresh_dir("align");
  write_gt_detections(d / "det");
  const CliRun r = run("--data '" + kSeq + "' --out '" + (d / "out").string() + "' --detections '" +
                           (d / "det").string() + "' --refine align --key-every 5",
                       d / "log.txt");
  ASSERT_EQ(r.code, 0) << r.output;
  size_t props = 0, failed = 0;
  const size_t at = r.output.find("key frames (detections read");
  ASSERT_NE(at, std::string::npos) << r.output;
  ASSERT_EQ(std::sscanf(r.output.c_str() + r.output.find("), ", at) + 3, "%zu alignment proposals (%zu failed", &props,
                        &failed),
            2)
      << r.output;
  EXPECT_GT(props, 20u);
  EXPECT_LT(failed, props);
  const CliRun m = run("--data '" + kSeq + "' --out '" + (d / "motion").string() + "' --detections '" +
                           (d / "det").string() + "' --refine none --key-every 5",
                       d / "log5.txt");
  ASSERT_EQ(m.code, 0) << m.output;
  // 3D HOTA on this sequence (2026-12-25): aligned 0.580, motion only 0.247; the rows the alignment keeps are
  // where they should be.
  const auto aligned = score(d / "out"), motion = score(d / "motion");
  EXPECT_GT(aligned.hota, motion.hota + 0.05) << aligned.hota << " vs " << motion.hota;
  // The temporal alignment across the rays (on by default) measures each car's motion from one frame to the next:
  // from key frames 0.5 m off sideways (a detector's noise, so the filter's velocities are wrong) it keeps the boxes
  // between key frames on the cars, which the predictions alone do not (3D HOTA 0.353 against 0.269, 2026-12-25).
  write_gt_detections(d / "jittered", 0.5);
  for (const char* t : {"on", "off"}) {
    const CliRun j = run("--data '" + kSeq + "' --out '" + (d / (std::string("j_") + t)).string() + "' --detections '" +
                             (d / "jittered").string() + "' --refine align --key-every 5 --temporal " + t,
                         d / (std::string("log_") + t + ".txt"));
    ASSERT_EQ(j.code, 0) << j.output;
  }
  const auto on = score(d / "j_on"), off = score(d / "j_off");
  EXPECT_GT(on.hota, off.hota + 0.04) << on.hota << " vs " << off.hota;
  EXPECT_EQ(run("--data '" + kSeq + "' --out '" + (d / "x").string() + "' --refine align --refine-weights w.safetensors",
                d / "log6.txt").code,
            2);
}

TEST(TrackCli, UsageErrorsExitTwo) {
  const fs::path d = fresh_dir("usage");
  const std::string io = "--data '" + kSeq + "' --out '" + (d / "out").string() + "' ";
  for (const std::string& args :
       {std::string(""), io + "--key-every 0", io + "--refine vs", io + "--frobnicate 1", io + "--max-frames -1",
        io + "--detections /tmp --weights x.safetensors", io + "--detections /tmp --detections-out /tmp/x",
        io + "--refine none --refine-weights x.safetensors", io + "--sequences ../0000", io + "--birth-score 2",
        io + "--min-score -0.1", io + "--refine-depth-noise 0", io + "--refine none --refine-depth-noise 2",
        io + "--key-every", io + "--refine align --temporal maybe", io + "--refine none --temporal on"}) {
    SCOPED_TRACE(args);
    const CliRun r = run(args, d / "log.txt");
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("snvc track --help"), std::string::npos) << r.output;
  }
  const CliRun h = run("--help", d / "log.txt");
  EXPECT_EQ(h.code, 0);
  EXPECT_NE(h.output.find("--key-every K"), std::string::npos);
}

TEST(TrackCli, BadInputFailsCleanly) {
  const fs::path d = fresh_dir("bad");
  write_gt_detections(d / "det");
  const fs::path data = d / "data";
  fs::copy(kSeq, data, fs::copy_options::recursive);
  const std::string args = "--data '" + data.string() + "' --out '" + (d / "out").string() + "' --detections '" +
                           (d / "det").string() + "' --refine none";
  auto expect_failure = [&](const std::string& what) {
    const CliRun r = run(args, d / "log.txt");
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find(what), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(d / "out" / "0000.txt"));
  };
  {
    SCOPED_TRACE("right image missing");
    fs::rename(data / "image_03/0000/000007.png", d / "keep.png");
    expect_failure("image_03/0000/000007.png");
    fs::rename(d / "keep.png", data / "image_03/0000/000007.png");
  }
  {
    SCOPED_TRACE("a gap in the frames");
    fs::rename(data / "image_02/0000/000004.png", d / "keep.png");
    expect_failure("frame 000004.png is missing");
    fs::rename(d / "keep.png", data / "image_02/0000/000004.png");
  }
  {
    SCOPED_TRACE("a PNG cut after its header");
    const fs::path p = data / "image_02/0000/000012.png";
    fs::copy_file(p, d / "keep.png");
    fs::resize_file(p, 2000);
    expect_failure("000012.png");
    fs::copy_file(d / "keep.png", p, fs::copy_options::overwrite_existing);
  }
  {
    SCOPED_TRACE("a malformed detection line");
    std::ofstream(d / "det/0000/000010.txt", std::ios::app) << "Car 0 0 0.1 1 2 3\n";
    expect_failure("det/0000/000010.txt:");
    write_gt_detections(d / "det");
  }
  {
    SCOPED_TRACE("the calibration missing");
    fs::rename(data / "calib/0000.txt", d / "keep.txt");
    expect_failure("calib/0000.txt");
    fs::rename(d / "keep.txt", data / "calib/0000.txt");
  }
  {
    SCOPED_TRACE("a sequence that does not exist");
    const CliRun r = run(args + " --sequences 0000,0042", d / "log.txt");
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find("sequence 0042 not found"), std::string::npos) << r.output;
  }
  // And with everything restored, it runs.
  const CliRun ok = run(args, d / "log.txt");
  EXPECT_EQ(ok.code, 0) << ok.output;
  fs::remove_all(d);
}
