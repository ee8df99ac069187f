// File helpers shared across the engine.
#pragma once
#include <string>

namespace snvc::util {

// Writes `data` to path via a temporary file in the same folder and a rename: readers never see a half-written file.
void write_atomically(const std::string& path, const std::string& data);

// Makes sure `dir` is a folder this process can write files into (creating it and its parents when missing) and
// that a file name of `longest_name` characters fits, temporary suffix of write_atomically included; throws
// InputError naming the folder otherwise. Cheap: commands call it before any expensive work, so that an unusable
// --out is reported in a second, not after the network build.
void prepare_output_dir(const std::string& dir, size_t longest_name);

}  // namespace snvc::util
