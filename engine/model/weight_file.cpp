#include "snvc/model/weight_file.hpp"

#include "snvc/error.hpp"

namespace snvc::model {

const char* weight_kind_name(WeightKind k) {
  switch (k) {
    case WeightKind::kMain: return "the main-scale network M";
    case WeightKind::kVernierA: return "V-A";
    case WeightKind::kVernierS: return "V-S";
  }
  return "?";
}

WeightFile open_weights(const std::string& path) {
  WeightFile w{WeightKind::kMain, SafeTensors::read(path), {}, {}};
  const auto meta = w.tensors.metadata().find("snvc_config");
  if (meta == w.tensors.metadata().end())
    throw Error(path + ": not an snvc weight file (no \"snvc_config\" in the safetensors metadata)");
  const std::string kind = model_kind(meta->second, path);
  if (kind == "snvc-m") {
    w.main = MainConfig::from_json(meta->second, path);
    return w;
  }
  w.kind = kind == "snvc-va" ? WeightKind::kVernierA : WeightKind::kVernierS;
  w.vernier = Config::from_json(meta->second, path);
  if (w.vernier.num_parts != 9)
    throw Error(path + ": the model predicts " + std::to_string(w.vernier.num_parts) +
                " parts; the refinement registers the centre and the 8 bird's-eye-view corners and needs num_parts = 9");
  return w;
}

void require_kind(const WeightFile& w, WeightKind wanted, const std::string& what_for) {
  if (w.kind == wanted) return;
  std::string why = w.path() + ": holds " + weight_kind_name(w.kind) + ", not " + weight_kind_name(wanted) + " (" +
                    what_for + ")";
  if (w.kind == WeightKind::kVernierS && wanted == WeightKind::kVernierA)
    why += ": V-S weights refine from M's geometric volume, not from images; they run in the cascade (snvc detect "
           "--refine vs, DetectorOptions::refine_weights)";
  throw Error(why);
}

void require_vernier(const WeightFile& w, const std::string& what_for) {
  if (w.kind == WeightKind::kMain)
    throw Error(w.path() + ": holds the main-scale network M, not a Vernier network (V-A or V-S) (" + what_for + ")");
}

}  // namespace snvc::model
