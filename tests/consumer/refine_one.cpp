// Refines the first car of one KITTI frame with the installed snvc's shipped V-A: refine_one DATA_DIR ID.
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <snvc/snvc.hpp>

int main(int argc, char** argv) {
  if (argc != 3) return std::fprintf(stderr, "usage: refine_one DATA_DIR ID\n"), 2;
  const std::string dir = argv[1], id = argv[2];
  try {
    snvc::Refiner refiner(SNVC_WEIGHTS_DIR "/snvc-va-tiny-synthetic.safetensors", {.batch = 1});
    const auto calib = snvc::kitti::read_calib_file(dir + "/calib/" + id + ".txt");
    const cv::Mat left = cv::imread(dir + "/image_2/" + id + ".png"), right = cv::imread(dir + "/image_3/" + id + ".png");
    for (auto o : snvc::kitti::read_label_file(dir + "/label_2/" + id + ".txt")) {
      if (o.type != "Car") continue;
      const double x = o.x, z = o.z;
      o.x += 0.3, o.z -= 0.4;
      const auto r = refiner.refine(left, right, calib, {o});
      std::printf("car at x %.2f z %.2f, proposal x %.2f z %.2f -> x %.2f z %.2f (%s)\n", x, z, o.x, o.z, r[0].box.x,
                  r[0].box.z, snvc::status_name(r[0].status));
      return r[0].status == snvc::RefinedBox::Status::kRefined ? 0 : 1;
    }
    return std::fprintf(stderr, "no car in frame %s\n", id.c_str()), 1;
  } catch (const std::exception& e) {
    return std::fprintf(stderr, "refine_one: %s\n", e.what()), 1;
  }
}
