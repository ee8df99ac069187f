// Fuzz target: the KITTI label parsers, line by line as read_label_file / read_tracking_file split a file: the
// object format and the tracking format (frame and track id first), and the writers on every line that parses (their
// output must parse again to the same type, ids and field count); and the whole input as a tracking seqmap.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "kitti/text.hpp"
#include "snvc/error.hpp"
#include "snvc/kitti/label.hpp"
#include "snvc/kitti/tracking.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  int n = 0;
  for (const auto& line : snvc::kitti::detail::split_lines(text)) {
    ++n;
    if (snvc::kitti::detail::split_ws(line).empty()) continue;
    try {
      const auto o = snvc::kitti::parse_label_line(line, "fuzz.txt", n);
      const auto back = snvc::kitti::parse_label_line(snvc::kitti::format_label_line(o), "fuzz.txt", n);
      if (back.type != o.type || back.score.has_value() != o.score.has_value()) std::abort();
    } catch (const snvc::Error&) {
    }
    try {
      const auto r = snvc::kitti::parse_tracking_line(line, "fuzz.txt", n);
      const auto back = snvc::kitti::parse_tracking_line(snvc::kitti::format_tracking_line(r), "fuzz.txt", n);
      if (back.frame != r.frame || back.track_id != r.track_id || back.object.type != r.object.type ||
          back.object.score.has_value() != r.object.score.has_value())
        std::abort();
    } catch (const snvc::Error&) {
    }
  }
  try {
    snvc::kitti::parse_seqmap(text, "fuzz.seqmap");
  } catch (const snvc::Error&) {
  }
  return 0;
}
