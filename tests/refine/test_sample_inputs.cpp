// refine::sample_inputs (snvc bench model's inputs): real boxes in order, as snvc refine builds them, cycled.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "snvc/error.hpp"
#include "snvc/geometry/roi.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/kitti/label.hpp"
#include "snvc/refine/sample_inputs.hpp"

namespace fs = std::filesystem;
using namespace snvc;

namespace {

const std::string kSample = std::string(SNVC_SOURCE_DIR) + "/tests/data/sample/training";

TEST(SampleInputs, RealBoxesInOrderThenRepeated) {
  const auto cfg = model::Config::preset_named("tiny");
  const std::vector<std::string> ids{"000000", "000001", "000003"};
  const auto one = refine::sample_inputs(cfg, kSample, ids, 64);
  ASSERT_GE(one.distinct, 2);
  ASSERT_LT(one.distinct, 64);  // the three frames hold fewer cars: the rest repeat
  EXPECT_GE(one.frames, 1);
  const size_t P = static_cast<size_t>(cfg.grid[0]) * cfg.grid[1] * cfg.grid[2], C = 3 * cfg.crop * cfg.crop;
  ASSERT_EQ(one.grids[0].size(), 64 * 2 * P);
  ASSERT_EQ(one.crops[1].size(), 64 * C);
  // The first box is the first frame's first Car label, its left grid as geometry::grid_coordinates gives it.
  const auto objects = kitti::read_label_file(kSample + "/label_2/000000.txt");
  const auto calib = kitti::read_calib_file(kSample + "/calib/000000.txt");
  auto car = std::find_if(objects.begin(), objects.end(), [](const kitti::Object& o) { return o.type == "Car"; });
  ASSERT_NE(car, objects.end());
  const geometry::Box3d b{car->h, car->w, car->l, car->x, car->y, car->z, car->ry};
  std::vector<float> grid(2 * P);
  geometry::grid_coordinates(b, cfg, calib.P[2], geometry::view_geometry(b, cfg, calib.P[2]).affine, grid.data());
  for (size_t i = 0; i < 2 * P; ++i) ASSERT_EQ(one.grids[0][i], grid[i]) << i;
  // Boxes differ from one another; slot distinct + i repeats slot i.
  EXPECT_NE(one.grids[0][0], one.grids[0][2 * P]);
  for (int v = 0; v < 2; ++v)
    for (size_t i = 0; i < 2 * P; i += 97) {
      ASSERT_EQ(one.grids[v][one.distinct * 2 * P + i], one.grids[v][i]);
      ASSERT_TRUE(std::isfinite(one.grids[v][i]));
    }
  for (size_t i = 0; i < C; i += 101) ASSERT_EQ(one.crops[1][(one.distinct + 1) * C + i], one.crops[1][C + i]);
  // n smaller than the boxes found: only the first n.
  const auto two = refine::sample_inputs(cfg, kSample, ids, 2);
  EXPECT_EQ(two.distinct, 2);
  for (size_t i = 0; i < 4 * P; i += 89) ASSERT_EQ(two.grids[1][i], one.grids[1][i]);
}

TEST(SampleInputs, NoUsableCarIsAnErrorNamingTheFolder) {
  const fs::path dir = fs::temp_directory_path() / ("snvc_sample_inputs_" + std::to_string(::getpid()));
  fs::create_directories(dir / "label_2");
  std::ofstream(dir / "label_2" / "000000.txt")
      << "Pedestrian 0.00 0 0.00 100.00 100.00 150.00 200.00 1.70 0.60 0.80 1.00 1.60 10.00 0.00\n";
  try {
    refine::sample_inputs(model::Config::preset_named("tiny"), dir.string(), {"000000"}, 4);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(dir.string()), std::string::npos) << e.what();
  }
  EXPECT_THROW(refine::sample_inputs(model::Config::preset_named("tiny"), kSample, {"000000"}, 0), Error);
  fs::remove_all(dir);
}

}  // namespace
