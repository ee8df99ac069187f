// KITTI split files (ImageSets/train.txt, val.txt): one frame id per line.
#pragma once
#include <string>
#include <vector>

namespace snvc::kitti {

// The ids in file order; blank lines are skipped. Errors (InputError, naming file and line): a missing file, a
// line with more than one token or a path-like id ('/', '.', '..'), a file that lists no frame.
std::vector<std::string> read_split_file(const std::string& path);

}  // namespace snvc::kitti
