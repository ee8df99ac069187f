// snvc eval --tracking (cmd_eval_tracking.cpp), reached from snvc eval (cmd_eval.cpp).
#pragma once
#include <string>
#include <vector>

namespace snvc::cli {

int run_eval_tracking(const std::vector<std::string>& args);

}  // namespace snvc::cli
