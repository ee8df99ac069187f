// Fuzz target: the safetensors reader and, when the file parses, the model config in its metadata (V-A / V-S and
// M). Every malformed input must end in snvc::Error; anything else (a crash, a hang, a sanitizer report, another
// exception) is a finding.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "snvc/error.hpp"
#include "snvc/model/config.hpp"
#include "snvc/model/main_config.hpp"
#include "snvc/model/safetensors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const auto st = snvc::model::SafeTensors::parse(std::vector<uint8_t>(data, data + size), "fuzz.safetensors");
    for (const auto& [name, info] : st.tensors())
      if (info.dtype == "F32") (void)st.floats(name);
    const auto meta = st.metadata().find("snvc_config");
    if (meta != st.metadata().end()) {
      const std::string kind = snvc::model::model_kind(meta->second, "fuzz.safetensors");
      if (kind == "snvc-m")
        (void)snvc::model::MainConfig::from_json(meta->second, "fuzz.safetensors");
      else
        (void)snvc::model::Config::from_json(meta->second, "fuzz.safetensors");
    }
  } catch (const snvc::Error&) {
  }
  return 0;
}
