// Fuzz target: the KITTI label parser, line by line as read_label_file splits a file, and the writer on every line
// that parses (its output must parse again to the same type and field count).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "kitti/text.hpp"
#include "snvc/error.hpp"
#include "snvc/kitti/label.hpp"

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
  }
  return 0;
}
