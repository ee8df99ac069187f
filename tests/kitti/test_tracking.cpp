// KITTI tracking label lines (snvc/kitti/tracking.hpp): the devkit's own lines round-trip byte for byte; the
// truncation level, frame and track id are integers in range; a file reports all its bad lines at once.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "common/error_of.hpp"
#include "snvc/kitti/tracking.hpp"

namespace fs = std::filesystem;
using namespace snvc::kitti;
using test::error_of;

namespace {

// The first two lines of KITTI's tracking training label_02/0000.txt, as the devkit writes them.
const std::string kDontCare =
    "0 -1 DontCare -1 -1 -10.000000 219.310000 188.490000 245.500000 218.560000 -1000.000000 -1000.000000 "
    "-1000.000000 -10.000000 -1.000000 -1.000000 -1.000000";
const std::string kVan =
    "0 0 Van 0 0 -1.793451 296.744956 161.752147 455.226042 292.372804 2.000000 1.823255 4.433886 -4.552284 "
    "1.858523 13.410495 -2.115488";

}  // namespace

TEST(KittiTracking, DevkitLinesRoundTrip) {
  const TrackedObject d = parse_tracking_line(kDontCare, "t.txt", 1);
  EXPECT_EQ(d.frame, 0);
  EXPECT_EQ(d.track_id, -1);
  EXPECT_EQ(d.object.type, "DontCare");
  EXPECT_EQ(d.object.truncated, -1);
  EXPECT_EQ(format_tracking_line(d), kDontCare);
  const TrackedObject v = parse_tracking_line(kVan, "t.txt", 2);
  EXPECT_EQ(v.track_id, 0);
  EXPECT_EQ(v.object.type, "Van");
  EXPECT_DOUBLE_EQ(v.object.z, 13.410495);
  EXPECT_DOUBLE_EQ(v.object.ry, -2.115488);
  EXPECT_FALSE(v.object.score.has_value());
  EXPECT_EQ(format_tracking_line(v), kVan);
  // A tracker's output line carries a score.
  const TrackedObject s = parse_tracking_line(kVan + " 0.8125", "t.txt", 3);
  ASSERT_TRUE(s.object.score.has_value());
  EXPECT_EQ(format_tracking_line(s), kVan + " 0.8125");
}

TEST(KittiTracking, TruncationLevels) {
  EXPECT_EQ(truncation_level(0.0), 0);
  EXPECT_EQ(truncation_level(0.0099), 0);
  EXPECT_EQ(truncation_level(0.01), 1);
  EXPECT_EQ(truncation_level(0.4999), 1);
  EXPECT_EQ(truncation_level(0.5), 2);
  EXPECT_EQ(truncation_level(1.0), 2);
}

TEST(KittiTracking, BadFieldsAreErrorsNamingFileLineAndField) {
  auto err = [](const std::string& line) { return error_of([&] { parse_tracking_line(line, "s.txt", 4); }); };
  EXPECT_NE(err("0 1 Car 0 0 0").find("s.txt:4: a KITTI tracking line has 17 fields (18 with score), found 6"),
            std::string::npos);
  const std::string tail = " Car 0 0 -1.79 296.7 161.7 455.2 292.3 2.0 1.8 4.4 -4.5 1.8 13.4 -2.1";
  EXPECT_NE(err("1.5 3" + tail).find("s.txt:4: frame: '1.5' is not an integer in 0..9999999"), std::string::npos);
  EXPECT_NE(err("-1 3" + tail).find("frame: '-1'"), std::string::npos);
  EXPECT_NE(err("2 -2" + tail).find("track id: '-2' is not an integer in -1.."), std::string::npos);
  const std::string frac = "2 3 Car 0.35 0 -1.79 296.7 161.7 455.2 292.3 2.0 1.8 4.4 -4.5 1.8 13.4 -2.1";
  EXPECT_NE(err(frac).find("truncated: '0.35' is not an integer in -1..2"), std::string::npos) << err(frac);
  EXPECT_NE(err("2 3" + tail.substr(0, tail.size() - 4) + "nan").find("rotation_y"), std::string::npos);
}

TEST(KittiTracking, FileReportsAllBadLinesAndWritesAtomically) {
  const fs::path dir = fs::temp_directory_path() / ("snvc_tracking_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / "0000.txt";
  std::ofstream(p) << kDontCare << "\r\n\n" << "x 0 Car\n" << kVan << "\n" << "0 0 Car 0 0 0 1 2 3 4 1 1 1 1 1 1 bad\n";
  const std::string msg = error_of([&] { read_tracking_file(p.string()); });
  EXPECT_NE(msg.find(p.string() + ":3: a KITTI tracking line has 17"), std::string::npos) << msg;
  EXPECT_NE(msg.find(p.string() + ":5: "), std::string::npos) << msg;
  EXPECT_NE(msg.find("(2 problems in " + p.string() + ")"), std::string::npos) << msg;
  const fs::path q = dir / "0001.txt";
  write_tracking_file(q.string(), {parse_tracking_line(kDontCare, "a", 1), parse_tracking_line(kVan, "a", 2)});
  const auto rows = read_tracking_file(q.string());
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(format_tracking_line(rows[1]), kVan);
  for (const auto& e : fs::directory_iterator(dir)) EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos);
  fs::remove_all(dir);
}

TEST(KittiTracking, SeqmapsParseStrictly) {
  const auto m = parse_seqmap("0000 empty 000000 000154\r\n\n0001 empty 000000 000447\n", "s.map");
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0], (std::pair<std::string, int>{"0000", 154}));
  EXPECT_EQ(m[1], (std::pair<std::string, int>{"0001", 447}));
  const std::string msg =
      error_of([] { parse_seqmap("0000 empty 0 10\n0001 empty 000000\n0002 empty 0 0\n0003 empty 0 1.5\n0000 empty 0 9\n", "s.map"); });
  EXPECT_NE(msg.find("s.map:2: a seqmap line is 'SEQUENCE empty FIRST FRAMES', found 3 fields"), std::string::npos) << msg;
  EXPECT_NE(msg.find("s.map:3: frame count: '0' is not an integer in 1..9999999"), std::string::npos) << msg;
  EXPECT_NE(msg.find("s.map:4: frame count: '1.5'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("s.map:5: sequence 0000 listed twice"), std::string::npos) << msg;
  EXPECT_NE(error_of([] { parse_seqmap("\n", "e.map"); }).find("e.map: no sequences in the seqmap"), std::string::npos);
  EXPECT_NE(error_of([] { read_seqmap("/nonexistent/x.map"); }).find("cannot open"), std::string::npos);
}
