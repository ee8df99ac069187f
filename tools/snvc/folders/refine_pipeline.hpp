// The `snvc refine` folder pipeline (part of the snvc program, not of the library; it streams into refine::BoxRefiner): KITTI-layout frames + proposal files in, refined KITTI label files out.
//   1. check and read every text input first (split, proposal files, calibrations; image files present,
//      PNG sizes of the left and right image equal), so malformed input fails before any output is written;
//   2. read the weights (config from the file's metadata) and build the network for a fixed batch;
//   3. per frame: read the images; per selected proposal the geometry of both views, the crops, the grids;
//      proposals behind either camera or not overlapping either image are copied through with a warning;
//      proposals are batched across frames; after each batch: filter, registration, refined x, z, ry, alpha;
//   4. a frame's output file is written (temporary name + rename) as soon as all its proposals are done;
//      lines in input order; unchanged fields are copied from the input text byte for byte.
// On any error the output files this run wrote are removed again, so a failed run leaves no output behind.
#pragma once
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "snvc/refine/postprocess.hpp"

namespace snvc::refine {

struct Options {
  std::string data;       // KITTI split folder: image_2/, image_3/, calib/
  std::string proposals;  // <id>.txt proposal files (KITTI label lines, 15 or 16 fields)
  std::string out;        // output folder (created when missing)
  std::string weights;    // snvc weight file (.safetensors with __metadata__["snvc_config"])
  std::string split;      // optional: file with one frame id per line
  std::vector<std::string> classes{"Car", "Van"};
  std::optional<double> min_score;  // proposals with a score below are copied through unrefined
  int batch = 4;                    // proposals per network run
  std::string device;               // Vulkan device (index or name substring); empty: SNVC_DEVICE / default
  PartsMode parts = PartsMode::kAll;
  std::string dump;  // optional folder for per-proposal PNGs
};

struct Progress {
  size_t frames_done = 0, frames_total = 0;
  size_t proposals_done = 0, proposals_total = 0;  // proposals that go through the network
  double elapsed_s = 0;
};

struct Summary {
  size_t frames = 0;
  size_t refined = 0;         // through the network, filter passed, box updated
  size_t filtered = 0;        // through the network, filter failed: copied through
  size_t passed_through = 0;  // behind a camera or outside an image: copied through with a warning
  size_t skipped = 0;         // class not selected or score below --min-score: copied through
  size_t network_proposals = 0;
  double seconds = 0;          // whole run
  double network_seconds = 0;  // inside VernierNet::run
  std::string device;
};

using ProgressFn = std::function<void(const Progress&)>;
using WarnFn = std::function<void(const std::string&)>;

// Throws snvc::Error (InputError naming file and line for malformed input) on any failure.
Summary run(const Options& opt, const ProgressFn& progress = {}, const WarnFn& warn = {});

// Output line of a refined proposal: the input's tokens with alpha (3), x (11), z (13) and, when `new_ry`, ry
// (14) replaced ("%.6f"); the other tokens are copied as they are.
std::string refined_line(const std::vector<std::string>& tokens, double alpha, double x, double z, double ry,
                         bool new_ry = true);

}  // namespace snvc::refine
