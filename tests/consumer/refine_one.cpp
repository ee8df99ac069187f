// Refines the first car of one KITTI frame with the installed snvc's shipped V-A: refine_one DATA_DIR ID.
#include <cstdio>
#include <snvc/kitti/calib.hpp>
#include <snvc/kitti/label.hpp>
#include <snvc/refine/box_refiner.hpp>
#include <snvc/util/image_io.hpp>

int main(int argc, char** argv) {
  if (argc != 3) return std::fprintf(stderr, "usage: refine_one DATA_DIR ID\n"), 2;
  const std::string dir = argv[1], id = argv[2];
  try {
    snvc::vk::Context ctx;
    const auto weights = snvc::model::SafeTensors::read(SNVC_WEIGHTS_DIR "/snvc-va-tiny-synthetic.safetensors");
    snvc::refine::BoxRefiner refiner(ctx, weights, 1);
    const auto calib = snvc::kitti::read_calib_file(dir + "/calib/" + id + ".txt");
    for (const auto& o : snvc::kitti::read_label_file(dir + "/label_2/" + id + ".txt")) {
      if (o.type != "Car") continue;
      const auto r = refiner.refine(snvc::util::read_rgb(dir + "/image_2/" + id + ".png"),
                                    snvc::util::read_rgb(dir + "/image_3/" + id + ".png"), calib,
                                    {{o.h, o.w, o.l, o.x + 0.3, o.y, o.z - 0.4, o.ry}});
      std::printf("car at x %.2f z %.2f, proposal x %.2f z %.2f -> refined x %.2f z %.2f (%s)\n", o.x, o.z,
                  o.x + 0.3, o.z - 0.4, r[0].x, r[0].z,
                  r[0].kind == snvc::refine::BoxRefiner::Result::Kind::kRefined ? "refined" : "not refined");
      return 0;
    }
    return std::fprintf(stderr, "no car in frame %s\n", id.c_str()), 1;
  } catch (const std::exception& e) {
    return std::fprintf(stderr, "refine_one: %s\n", e.what()), 1;
  }
}
