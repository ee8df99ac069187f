// KITTI label and calib I/O: round trips, tolerated real-file quirks, and errors that name file and line.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <functional>
#include <fstream>

#include "snvc/error.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/kitti/label.hpp"

namespace fs = std::filesystem;
using namespace snvc::kitti;

namespace {

fs::path temp_file(const std::string& name, const std::string& text) {
  fs::path p = fs::temp_directory_path() / ("snvc_kitti_" + std::to_string(::getpid()) + "_" + name);
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const snvc::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(KittiLabel, ParsesFifteenAndSixteenFields) {
  auto o = parse_label_line("Car 0.81 0 -2.08 812.76 184.44 1241.00 374.00 1.46 1.56 4.11 2.54 1.55 4.31 -1.58", "f", 1);
  EXPECT_EQ(o.type, "Car");
  EXPECT_DOUBLE_EQ(o.truncated, 0.81);
  EXPECT_DOUBLE_EQ(o.box2d[2], 1241.0);
  EXPECT_DOUBLE_EQ(o.l, 4.11);
  EXPECT_DOUBLE_EQ(o.z, 4.31);
  EXPECT_FALSE(o.score.has_value());
  auto d = parse_label_line("Car 0 0 0 1 2 3 4 1.5 1.6 3.9 1 2 30 0.1 0.875\r", "f", 1);
  ASSERT_TRUE(d.score.has_value());
  EXPECT_DOUBLE_EQ(*d.score, 0.875);
}

TEST(KittiLabel, FileToleratesBlankLinesCrlfAndSpaces) {
  auto p = temp_file("ok.txt",
                     "Car 0.00 1 -1.85 733.06 182.54 934.34 317.95 1.45 1.49 3.79 2.73 1.60 9.79 -1.58  \r\n"
                     "\r\n  DontCare -1 -1 -10 579.44 175.79 595.04 188.10 -1 -1 -1 -1000 -1000 -1000 -10\n\n\n");
  auto objs = read_label_file(p.string());
  ASSERT_EQ(objs.size(), 2u);
  EXPECT_EQ(objs[1].type, "DontCare");
  EXPECT_EQ(objs[1].occluded, -1);
  fs::remove(p);
}

TEST(KittiLabel, ErrorsNameFileAndLine) {
  auto p = temp_file("bad.txt",
                     "Car 0 0 0 1 2 3 4 1.5 1.6 3.9 1 2 30 0.1\n"
                     "Car 0 0 0 1 2 3 4 1.5 1.6 3.9 1 2 nan 0.1\n");
  const std::string msg = error_of([&] { read_label_file(p.string()); });
  EXPECT_NE(msg.find(p.string() + ":2:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("z"), std::string::npos) << msg;
  fs::remove(p);
  EXPECT_NE(error_of([] { parse_label_line("Car 0 0 0 1 2 3", "x.txt", 7); }).find("x.txt:7: a KITTI label line has 15"),
            std::string::npos);
  EXPECT_NE(error_of([] { read_label_file("/nonexistent/000001.txt"); }).find("cannot open"), std::string::npos);
}

TEST(KittiLabel, FormatRoundTrips) {
  Object o{"Car", 0.25, 2, -1.5, {10.5, 20.25, 100, 80}, 1.53, 1.63, 3.88, -2.5, 1.7, 25.3, 1.57, 0.93};
  auto back = parse_label_line(format_label_line(o), "f", 1);
  EXPECT_EQ(back.type, o.type);
  EXPECT_NEAR(back.box2d[1], 20.25, 0.006);
  EXPECT_NEAR(back.z, 25.3, 0.006);
  ASSERT_TRUE(back.score.has_value());
  EXPECT_NEAR(*back.score, 0.93, 1e-4);
}

// Regression: format_label_line used snprintf's return value as the length of a 512-byte buffer: x = z = 1e308
// prints 698 characters and the line was read 186 bytes past the buffer (ASan: stack-buffer-overflow).
TEST(KittiLabel, FormatsValuesOfAnyLength) {
  Object o{"Car", 0, 0, 0, {1, 2, 3, 4}, 1.5, 1.6, 3.9, 1e308, 1.7, 1e308, 0.5, 0.75};
  const std::string line = format_label_line(o);
  EXPECT_GT(line.size(), 600u);
  const Object back = parse_label_line(line, "f", 1);
  EXPECT_DOUBLE_EQ(back.x, 1e308);
  EXPECT_DOUBLE_EQ(back.z, 1e308);
  ASSERT_TRUE(back.score.has_value());
  EXPECT_NEAR(*back.score, 0.75, 1e-9);
  Object t = o;
  t.type = std::string(2000, 'C');  // a long type string, too
  EXPECT_EQ(format_label_line(t).substr(0, 2001), t.type + " ");
}

TEST(KittiText, NumbersAreDecimalOnlyAndErrorsSayWhy) {
  const auto bad = [](const std::string& tok) {
    return error_of([&] { parse_label_line("Car 0 0 0 1 2 3 4 1.5 1.6 3.9 " + tok + " 2 30 0.1", "f.txt", 3); });
  };
  for (const char* tok : {"0x1p-1", "inf", "-inf", "nan", "infinity", "1e", "e5", ".", "-", "1.5.2", "1,5", "0x10"})
    EXPECT_NE(bad(tok).find("f.txt:3: x: '" + std::string(tok) + "' is not a decimal number"), std::string::npos)
        << tok << ": " << bad(tok);
  EXPECT_NE(bad("1e309").find("is out of range"), std::string::npos) << bad("1e309");
  // 1e-320 is a finite (subnormal) number: taken as it is
  EXPECT_EQ(parse_label_line("Car 0 0 0 1 2 3 4 1.5 1.6 3.9 1e-320 2 30 0.1", "f", 1).x, 1e-320);
  // Found by fuzzing (tools/fuzz/run.sh label): a NUL byte inside the type was accepted, and the type written
  // back was cut at it.
  const std::string nul_type = std::string("Car\0\0x", 6) + " 0 0 0 1 2 3 4 1.5 1.6 3.9 1 2 30 0.1";
  EXPECT_NE(error_of([&] { parse_label_line(nul_type, "f.txt", 2); }).find("f.txt:2: the object type has a non-printable character (byte 0)"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_label_line("Car\x7f 0 0 0 1 2 3 4 1.5 1.6 3.9 1 2 30 0.1", "f", 1); }).find("non-printable"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_label_line("Car 0 -1.11e72 0 1 2 3 4 1.5 1.6 3.9 1 2 30 0.1", "f", 1); })
                .find("occluded: '-1.11e72' is not -1, 0, 1, 2 or 3"),
            std::string::npos);  // found by fuzzing: the int conversion overflowed
  EXPECT_NE(error_of([] { parse_label_line("Car 0 4 0 1 2 3 4 1.5 1.6 3.9 1 2 30 0.1", "f", 1); }).find("occluded"),
            std::string::npos);
  for (const char* tok : {"+1.5", "-.5", "5.", "1E+3", "-2.5e-3", "0007"})
    EXPECT_NO_THROW(parse_label_line("Car 0 0 0 1 2 3 4 1.5 1.6 3.9 " + std::string(tok) + " 2 30 0.1", "f", 1))
        << tok;
}

TEST(KittiCalib, ReadsRealLayoutAndRoundTrips) {
  const std::string text =
      "P0: 7.215377e+02 0 6.095593e+02 0 0 7.215377e+02 1.728540e+02 0 0 0 1 0\n"
      "P1: 7.215377e+02 0 6.095593e+02 -3.875744e+02 0 7.215377e+02 1.728540e+02 0 0 0 1 0\n"
      "P2: 7.215377e+02 0 6.095593e+02 4.485728e+01 0 7.215377e+02 1.728540e+02 2.163791e-01 0 0 1 2.745884e-03\n"
      "P3: 7.215377e+02 0 6.095593e+02 -3.395242e+02 0 7.215377e+02 1.728540e+02 2.199936e+00 0 0 1 2.729905e-03\n"
      "R0_rect: 9.999239e-01 9.837760e-03 -7.445048e-03 -9.869795e-03 9.999421e-01 -4.278459e-03 "
      "7.402527e-03 4.351614e-03 9.999631e-01\n"
      "Tr_velo_to_cam: 7.533745e-03 -9.999714e-01 -6.166020e-04 -4.069766e-03 1.480249e-02 7.280733e-04 "
      "-9.998902e-01 -7.631618e-02 9.998621e-01 7.523790e-03 1.480755e-02 -2.717806e-01\r\n\n";
  auto p = temp_file("calib.txt", text);
  Calib c = read_calib_file(p.string());
  EXPECT_DOUBLE_EQ(c.P[2](0, 0), 721.5377);
  EXPECT_DOUBLE_EQ(c.P[3](0, 3), -339.5242);
  EXPECT_NEAR(c.baseline(), (44.85728 + 339.5242) / 721.5377, 1e-12);
  EXPECT_TRUE(c.has_velo);
  EXPECT_FALSE(c.has_imu);
  write_calib_file(p.string(), c);
  Calib d = read_calib_file(p.string());
  EXPECT_NEAR((d.P[3] - c.P[3]).norm(), 0.0, 1e-9);
  EXPECT_NEAR((d.R0_rect - c.R0_rect).norm(), 0.0, 1e-12);
  fs::remove(p);
}

TEST(KittiCalib, AKeyGivenTwiceIsAnError) {
  const std::string p2 = "P2: 700 0 600 45 0 700 170 0 0 0 1 0\n";
  std::string text = "P0: 700 0 600 0 0 700 170 0 0 0 1 0\nP1: 700 0 600 -380 0 700 170 0 0 0 1 0\n" + p2 +
                     "P3: 700 0 600 -340 0 700 170 0 0 0 1 0\nR0_rect: 1 0 0 0 1 0 0 0 1\n";
  auto ok = temp_file("calib_ok.txt", text);
  EXPECT_NO_THROW(read_calib_file(ok.string()));
  auto twice = temp_file("calib_twice.txt", text + p2);
  EXPECT_NE(error_of([&] { read_calib_file(twice.string()); }).find(":6: P2 given twice (also on line 3)"),
            std::string::npos)
      << error_of([&] { read_calib_file(twice.string()); });
  auto alias = temp_file("calib_alias.txt", text + "R_rect: 1 0 0 0 1 0 0 0 1\n");
  EXPECT_NE(error_of([&] { read_calib_file(alias.string()); }).find("R_rect given twice (also on line 5)"),
            std::string::npos);
  fs::remove(ok);
  fs::remove(twice);
  fs::remove(alias);
}

TEST(KittiCalib, MissingKeyAndShortLineAreErrors) {
  auto p = temp_file("short.txt", "P0: 1 2 3\n");
  EXPECT_NE(error_of([&] { read_calib_file(p.string()); }).find(":1: P0 needs 12 numbers, found 3"), std::string::npos);
  auto q = temp_file("missing.txt", "P0: 1 0 0 0 0 1 0 0 0 0 1 0\n");
  EXPECT_NE(error_of([&] { read_calib_file(q.string()); }).find("missing P1"), std::string::npos);
  fs::remove(p);
  fs::remove(q);
}

// Every problem of a file in one error, each with its line, and a count (the first 20 listed).
TEST(KittiProblems, ALabelFileReportsAllItsBadLinesAtOnce) {
  const std::string good = "Car 0.00 0 -1.57 100 150 200 250 1.50 1.60 3.90 1.00 1.60 20.00 0.10\n";
  auto p = temp_file("many_bad.txt", good + "Car 0 0 0 1 2 3\n" + good + "Car 0.00 0 x 100 150 200 250 1.5 1.6 3.9 1 1.6 20 0.1\n" +
                                         "\n" + "Car 0.00 0 0 100 150 200 250 1.5 1.6 3.9 1 1.6 nan 0.1\n");
  const std::string msg = error_of([&] { read_label_file(p.string()); });
  for (const char* where : {":2: ", ":4: ", ":6: "}) EXPECT_NE(msg.find(p.string() + where), std::string::npos) << msg;
  EXPECT_EQ(msg.find(":1: "), std::string::npos) << msg;
  EXPECT_NE(msg.find("(3 problems in " + p.string() + ")"), std::string::npos) << msg;
  std::string many;
  for (int i = 0; i < 25; ++i) many += "Car 1 2\n";
  auto q = temp_file("very_many_bad.txt", many);
  const std::string m2 = error_of([&] { read_label_file(q.string()); });
  EXPECT_NE(m2.find(":20: "), std::string::npos);
  EXPECT_EQ(m2.find(":21: "), std::string::npos);
  EXPECT_NE(m2.find("... and 5 more"), std::string::npos) << m2;
  EXPECT_NE(m2.find("(25 problems in "), std::string::npos) << m2;
  // One problem: the message as it always was, no count.
  auto r = temp_file("one_bad.txt", good + "Car 0 0 0 1 2 3\n");
  EXPECT_EQ(error_of([&] { read_label_file(r.string()); }).find("problems in"), std::string::npos);
  for (const auto& f : {p, q, r}) fs::remove(f);
}

TEST(KittiProblems, ACalibrationReportsAllItsProblemsAtOnce) {
  auto p = temp_file("calib_bad.txt", "P0: 1 2 3\nP1: 700 0 600 -380 0 700 170 0 0 0 1 0\nPX: 1 2\n"
                                      "P2: 700 0 600 45 0 700 170 0 0 0 1 0\nP2: 700 0 600 45 0 700 170 0 0 0 1 0\n");
  const std::string msg = error_of([&] { read_calib_file(p.string()); });
  EXPECT_NE(msg.find(":1: P0 needs 12 numbers, found 3"), std::string::npos) << msg;
  EXPECT_NE(msg.find(":3: unknown calibration key 'PX'"), std::string::npos) << msg;
  EXPECT_NE(msg.find(":5: P2 given twice (also on line 4)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing P3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing R0_rect"), std::string::npos) << msg;
  EXPECT_EQ(msg.find("missing P0"), std::string::npos) << msg;  // P0's own line is the problem
  EXPECT_NE(msg.find("(5 problems in "), std::string::npos) << msg;
  fs::remove(p);
}
