// One opener for snvc weight files: the safetensors tensors, the kind of network their "snvc_config" metadata says
// they hold (M, V-A or V-S) and that config, parsed and validated. Every kind check and its message lives here.
#pragma once
#include <string>

#include "snvc/model/config.hpp"
#include "snvc/model/main_config.hpp"
#include "snvc/model/safetensors.hpp"

namespace snvc::model {

enum class WeightKind { kMain, kVernierA, kVernierS };

// "the main-scale network M", "V-A", "V-S".
const char* weight_kind_name(WeightKind k);

struct WeightFile {
  WeightKind kind = WeightKind::kMain;
  SafeTensors tensors;
  MainConfig main;    // kind == kMain
  Config vernier;     // kind == kVernierA or kVernierS (num_parts = 9: the registration needs all 9 parts)
  const std::string& path() const { return tensors.path(); }
};

// Reads and validates `path`; throws snvc::Error naming the file for an unreadable or malformed file, a file
// without "snvc_config" metadata, an unknown model, or a config that breaks a constraint.
WeightFile open_weights(const std::string& path);

// Throws snvc::Error "<path>: holds <kind>, not <wanted> (<what_for>)" unless w.kind == wanted; V-S where V-A is
// wanted also says that V-S refines from M's volume, so only in the cascade.
void require_kind(const WeightFile& w, WeightKind wanted, const std::string& what_for);
// The same for "V-A or V-S" (a Vernier network, as the cascade takes either).
void require_vernier(const WeightFile& w, const std::string& what_for);

}  // namespace snvc::model
