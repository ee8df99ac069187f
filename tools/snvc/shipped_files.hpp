// Where the `snvc` program finds the files shipped with it (weights, the cascade policy, the benchmark's sample
// frames), so that one binary works from the build tree and installed (`cmake --install build --prefix P`):
//   1. weights and policies: SNVC_WEIGHTS_DIR/<file name>, when that variable is set;
//   2. an installed program (its folder's ../share/snvc exists): P/share/snvc/<installed path>;
//   3. a program in the build tree: the source tree it was built from (SNVC_SOURCE_DIR). An installed program
//      never looks there.
// The per-file variables (SNVC_WEIGHTS, SNVC_M_WEIGHTS, SNVC_VS_WEIGHTS) and command-line options come first; the
// commands handle those.
#pragma once
#include <string>

namespace snvc::cli {

// A shipped weight or policy file by name, e.g. "snvc-va-tiny-synthetic.safetensors" (weights/ in the source
// tree, share/snvc/weights/ installed).
std::string shipped_weights(const std::string& name);

// The bundled sample's training folder (tests/data/sample/training in the source tree, share/snvc/sample/training
// installed): `snvc bench model`'s default inputs.
std::string shipped_sample_data();

}  // namespace snvc::cli
