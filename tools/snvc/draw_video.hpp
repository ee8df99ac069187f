// snvc draw --video (cmd_draw_video.cpp), reached from snvc draw (cmd_draw.cpp).
#pragma once
#include <string>
#include <vector>

namespace snvc::cli {

int run_draw_video(const std::vector<std::string>& args);

}  // namespace snvc::cli
