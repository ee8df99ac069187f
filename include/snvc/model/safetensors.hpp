// safetensors files: u64 little-endian header length N, N bytes of JSON
//   {"<name>": {"dtype": "F32", "shape": [..], "data_offsets": [begin, end]}, ..., "__metadata__": {str: str}}
// then the raw little-endian tensor bytes (offsets relative to the end of the header).
// The reader validates everything before use and never reads outside the file.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace snvc::model {

struct TensorInfo {
  std::string dtype;            // F32, F16, F64, I64, I32, U8, BOOL, ...
  std::vector<int64_t> shape;
  uint64_t begin = 0, end = 0;  // byte range in the data section
  int64_t numel() const;
};

class SafeTensors {
 public:
  static constexpr uint64_t kMaxHeaderBytes = 100ull << 20;
  // Reads and validates the whole file; throws snvc::Error naming the file (and tensor) on any defect.
  static SafeTensors read(const std::string& path);
  static SafeTensors parse(std::vector<uint8_t> bytes, const std::string& where);

  const std::string& path() const { return path_; }
  const std::map<std::string, std::string>& metadata() const { return metadata_; }
  const std::map<std::string, TensorInfo>& tensors() const { return tensors_; }
  bool has(const std::string& name) const { return tensors_.count(name) > 0; }
  const TensorInfo& info(const std::string& name) const;
  // An F32 tensor's values; rejects other dtypes and NaN/Inf values, naming the tensor.
  std::vector<float> floats(const std::string& name) const;

 private:
  std::string path_;
  std::vector<uint8_t> bytes_;
  uint64_t data_start_ = 0;
  std::map<std::string, std::string> metadata_;
  std::map<std::string, TensorInfo> tensors_;
};

// Writes F32 tensors (name -> (shape, values)) and metadata atomically (temporary file + rename).
struct NamedTensor {
  std::vector<int64_t> shape;
  std::vector<float> values;
};
void write_safetensors(const std::string& path, const std::map<std::string, NamedTensor>& tensors,
                       const std::map<std::string, std::string>& metadata);

}  // namespace snvc::model
