// Fuzz target: the KITTI calibration parser (what read_calib_file does after reading the file).
#include <cstddef>
#include <cstdint>
#include <string>

#include "snvc/error.hpp"
#include "snvc/kitti/calib.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    (void)snvc::kitti::parse_calib_text(std::string(reinterpret_cast<const char*>(data), size), "fuzz.txt");
  } catch (const snvc::Error&) {
  }
  return 0;
}
