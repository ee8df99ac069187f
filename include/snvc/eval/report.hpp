// Output of `snvc eval`: the terminal table, the JSON file and the precision-recall plots.
#pragma once
#include <string>
#include <vector>

#include "snvc/eval/kitti_eval.hpp"

namespace snvc::eval {

// The table: per class, rows 2D / AOS / BEV / 3D, columns easy / moderate / hard for R11 then R40, in percent
// with 2 decimals; "-" where the devkit would not evaluate the metric (with the reason below the table).
std::string format_table(const EvalResult& r);

// The JSON document (see docs/cli.md, "snvc eval", for its layout); `inputs` are recorded as given.
std::string format_json(const EvalResult& r, const std::string& gt_dir, const std::string& det_dir,
                        const std::string& split_file);

// format_json written to `path` atomically (a temporary file renamed into place).
void write_json(const EvalResult& r, const std::string& path, const std::string& gt_dir,
                const std::string& det_dir, const std::string& split_file);

// Writes, per evaluated class and metric, the devkit's plot data `<class>_<kind>.txt` (41 lines: nominal
// recall i/40, then easy, moderate, hard) and a PNG of the curves, `<class>_<kind>.png`, where kind is
// detection (2D), orientation (AOS), detection_ground (BEV) or detection_3d (3D). Creates `dir` when
// missing. Returns the paths written.
std::vector<std::string> write_plots(const EvalResult& r, const std::string& dir);

}  // namespace snvc::eval
