// `snvc bench ops`: time and GFLOP/s of the model's heavy layer shapes on the selected device.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <map>
#include <memory>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include "bench_inputs.hpp"
#include "command.hpp"
#include "shipped_files.hpp"
#include "snvc/error.hpp"
#include "snvc/model/config.hpp"
#include "snvc/model/main_config.hpp"
#include "snvc/model/main_net.hpp"
#include "snvc/model/safetensors.hpp"
#include "snvc/model/weight_file.hpp"
#include "snvc/model/vernier_net.hpp"
#include "snvc/ops/conv.hpp"
#include "snvc/util/file_io.hpp"
#include "snvc/vk/context.hpp"

namespace {

using snvc::ops::ConvParams;

struct OpCase {
  std::string name;
  ConvParams p;
  snvc::vk::Shape in;
};

ConvParams conv(int dims, int ci, int co, int k, int s, int pad, int dil = 1) {
  ConvParams p;
  p.dims = dims, p.cin = ci, p.cout = co;
  p.kernel = {k, k, k}, p.stride = {s, s, s}, p.pad = {pad, pad, pad}, p.dilation = {dil, dil, dil};
  p.act = snvc::ops::Activation::kRelu;
  return p;
}

std::vector<OpCase> heavy_cases() {
  ConvParams de = conv(3, 64, 64, 3, 2, 1);
  de.transposed = true, de.output_padding = {1, 1, 1}, de.act = snvc::ops::Activation::kNone;
  return {
      {"conv3d 7^3 64->32  on 16x64x96", conv(3, 64, 32, 7, 1, 3), {1, 64, 16, 64, 96}},
      {"conv3d 5^3 32->32  on 16x64x96", conv(3, 32, 32, 5, 1, 2), {1, 32, 16, 64, 96}},
      {"conv3d 3^3 32->32  on 16x64x96", conv(3, 32, 32, 3, 1, 1), {1, 32, 16, 64, 96}},
      {"conv3d 3^3 64->32  on 16x64x96", conv(3, 64, 32, 3, 1, 1), {1, 64, 16, 64, 96}},
      {"conv3d 7^3 32->16  on 16x32x48 (tiny)", conv(3, 32, 16, 7, 1, 3), {1, 32, 16, 32, 48}},
      {"conv3d 5^3 16->16  on 16x32x48 (tiny)", conv(3, 16, 16, 5, 1, 2), {1, 16, 16, 32, 48}},
      {"conv3d 3^3 32->16  on 16x32x48 (tiny)", conv(3, 32, 16, 3, 1, 1), {1, 32, 16, 32, 48}},
      {"deconv3d 3^3 64->64 8x32x48 ->16x64x96", de, {1, 64, 8, 32, 48}},
      {"conv2d 3x3 64->64  on 128x192", conv(2, 64, 64, 3, 1, 1), {1, 64, 128, 192}},
      {"conv2d 3x3 256->64 on 128x192", conv(2, 256, 64, 3, 1, 1), {1, 256, 128, 192}},
      // The paper model's HRNet branches (left and right crops).
      {"conv2d 3x3 32->32 on 128x128 x2 (paper)", conv(2, 32, 32, 3, 1, 1), {2, 32, 128, 128}},
      {"conv2d 3x3 64->64 on 64x64 x2 (paper)", conv(2, 64, 64, 3, 1, 1), {2, 64, 64, 64}},
      {"conv2d 3x3 128->128 on 32x32 x2 (paper)", conv(2, 128, 128, 3, 1, 1), {2, 128, 32, 32}},
      {"conv2d 3x3 256->256 on 16x16 x2 (paper)", conv(2, 256, 256, 3, 1, 1), {2, 256, 16, 16}},
      {"conv2d 3x3 256->32 on 128x128 x2 (paper)", conv(2, 256, 32, 3, 1, 1), {2, 256, 128, 128}},
      // The tiny model's HRNet stage 1 at batch 16 (left and right crops: 32 maps).
      {"conv2d 1x1 64->256 on 32x32 x32 (tiny)", conv(2, 64, 256, 1, 1, 0), {32, 64, 32, 32}},
      {"conv2d 1x1 256->64 on 32x32 x32 (tiny)", conv(2, 256, 64, 1, 1, 0), {32, 256, 32, 32}},
      {"conv2d 3x3 64->64  on 32x32 x32 (tiny)", conv(2, 64, 64, 3, 1, 1), {32, 64, 32, 32}},
      {"conv2d 3x3 16->16  on 32x32 x32 (tiny)", conv(2, 16, 16, 3, 1, 1), {32, 16, 32, 32}},
      {"conv2d 3x3 32->32  on 16x16 x32 (tiny)", conv(2, 32, 32, 3, 1, 1), {32, 32, 16, 16}},
      {"conv2d 3x3 64->64  on 8x8 x32 (tiny)", conv(2, 64, 64, 3, 1, 1), {32, 64, 8, 8}},
      {"conv2d 3x3 256->16 on 32x32 x32 (tiny)", conv(2, 256, 16, 3, 1, 1), {32, 256, 32, 32}},
      {"conv2d 3x3 128->128 on 16x24 x16 (tiny)", conv(2, 128, 128, 3, 1, 1), {16, 128, 16, 24}},
      {"conv2d 3x3 64->9 on 48x32 x16 (tiny)", conv(2, 64, 9, 3, 1, 1), {16, 64, 48, 32}},
      {"conv3d 3^3 16->16 on 16x32x48 x16 (tiny)", conv(3, 16, 16, 3, 1, 1), {16, 16, 16, 32, 48}},
      {"conv3d 3^3 32->32 on 8x16x24 x16 (tiny)", conv(3, 32, 32, 3, 1, 1), {16, 32, 8, 16, 24}},
      {"conv3d 3^3 32->16 on 16x32x48 x16 (tiny)", conv(3, 32, 16, 3, 1, 1), {16, 32, 16, 32, 48}},
      {"conv3d 5^3 16->16 on 16x32x48 x16 (tiny)", conv(3, 16, 16, 5, 1, 2), {16, 16, 16, 32, 48}},
  };
}

// Bad command-line arguments: reported with exit code 2 (other errors exit with 1).
struct UsageError : snvc::Error {
  using snvc::Error::Error;
};

// std::stoi that reports a usage error naming the option.
int parse_int(const std::string& option, const std::string& v) {
  size_t used = 0;
  int n = 0;
  try {
    n = std::stoi(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != v.size()) throw UsageError(option + ": '" + v + "' is not an integer");
  return n;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

int bench_ops(const std::vector<std::string>& args) {
  int reps = 5;
  std::string filter;
  bool per_dispatch = false;
  std::string algos = "both";
  int tile = 0, tile_y = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--reps" && i + 1 < args.size()) reps = std::max(1, parse_int("--reps", args[++i]));
    else if (args[i] == "--conv" && i + 1 < args.size()) {
      algos = args[++i];
      if (algos != "both" && algos != "direct" && algos != "winograd")
        throw UsageError("bench ops: --conv must be both, direct or winograd, got '" + algos + "'");
    } else if (args[i] == "--winograd-tile" && i + 1 < args.size()) {
      tile = parse_int("--winograd-tile", args[++i]);
      if (tile < 1) throw UsageError("bench ops: --winograd-tile must be >= 1");
    } else if (args[i] == "--winograd-tile-y" && i + 1 < args.size()) {
      tile_y = parse_int("--winograd-tile-y", args[++i]);
      if (tile_y < 0) throw UsageError("bench ops: --winograd-tile-y must be >= 0");
    }
    else if (args[i] == "--filter" && i + 1 < args.size()) filter = args[++i];
    else if (args[i] == "--per-dispatch") per_dispatch = true;
    else throw UsageError("bench ops: unknown argument '" + args[i] + "' (see snvc bench --help)");
  }
  snvc::vk::ContextOptions o;
  o.timestamps = per_dispatch;
  snvc::vk::Context ctx(o);
  std::printf("device: %s (%s)\n", ctx.info().name.c_str(), ctx.info().driver.c_str());
  std::printf("%-42s %10s %10s %10s %9s %10s\n", "op", "median ms", "min ms", "GFLOP", "GFLOP/s", "1st run ms");
  double first_total = 0;
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<OpCase> cases;
  for (auto c : heavy_cases()) {
    if (!filter.empty() && c.name.find(filter) == std::string::npos) continue;
    if (algos != "winograd") cases.push_back(c);
    if (algos == "direct" || !snvc::ops::winograd_supported(c.p)) continue;
    c.p.algo = snvc::ops::ConvAlgo::kWinograd;
    c.p.winograd_tile = tile ? tile : snvc::ops::winograd_default_tile(c.p.kernel[2]);
    if (c.p.winograd_tile + c.p.kernel[2] - 1 > 10) continue;  // no such F(m, r) (winograd_1d)
    c.name += " W" + std::to_string(c.p.winograd_tile);
    c.p.winograd_tile_y = tile_y;
    if (tile_y) {
      // Along y as well: stride and dilation 1 along y, alpha_y <= 8 (conv_winograd.cpp).
      if (c.p.stride[1] != 1 || c.p.dilation[1] != 1 || c.p.kernel[1] < 2 || tile_y + c.p.kernel[1] - 1 > 8) continue;
      c.name += "xY" + std::to_string(tile_y);
    }
    cases.push_back(c);
  }
  for (const auto& c : cases) {
    int taps = 1;
    for (int a = c.p.dims == 3 ? 0 : 1; a < 3; ++a) taps *= c.p.kernel[a];
    snvc::ops::ConvWeights w;
    w.weight.resize(static_cast<size_t>(c.p.cin) * c.p.cout * taps);
    for (auto& x : w.weight) x = u(rng) * 0.05f;
    snvc::ops::Conv op(ctx, c.p, w, c.name);
    auto in = snvc::vk::Tensor::create(ctx, c.in, "input");
    std::vector<float> data(static_cast<size_t>(in.numel()));
    for (auto& x : data) x = u(rng);
    in.upload(ctx, data);
    auto out = snvc::vk::Tensor::create(ctx, op.output_shape(c.in), "output");
    snvc::vk::Recorder rec(ctx);
    const auto t_first = std::chrono::steady_clock::now();
    op.record(rec, in, out);
    rec.submit_and_wait();  // warm-up: pipeline creation and the driver's JIT at first dispatch
    const double first_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_first).count();
    std::vector<double> ms;
    for (int r = 0; r < reps; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      rec.submit_and_wait();
      ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    const double gflop = 2.0 * snvc::ops::conv_macs(c.p, c.in) * 1e-9;
    const double med = median(ms);
    first_total += first_ms - med;
    std::printf("%-42s %10.1f %10.1f %10.2f %9.1f %10.1f\n", c.name.c_str(), med,
                *std::min_element(ms.begin(), ms.end()), gflop, gflop / (med * 1e-3), first_ms);
    if (per_dispatch)
      for (const auto& t : rec.timings()) std::printf("    %-38s %10.2f ms (last run)\n", t.label.c_str(), t.ms);
    std::fflush(stdout);
  }
  std::printf("(time = submit + wait of one recorded command buffer incl. the input re-layout; median of %d runs "
              "after a warm-up; \"W m\": Winograd F(m, r) along x, its GFLOP/s in the direct conv's FLOPs)\n", reps);
  std::printf("startup: %zu pipelines created in %.1f ms; first runs exceed the median runs by %.1f ms in total (pipeline creation + JIT); "
              "pipeline cache %s (%zu bytes loaded)\n",
              ctx.pipelines().size(), ctx.pipelines().total_create_ms(), first_total,
              ctx.pipelines().cache_file().c_str(), ctx.pipelines().loaded_bytes());
  return 0;
}

std::vector<int> parse_batches(const std::string& s) {
  std::vector<int> out;
  size_t pos = 0;
  while (pos <= s.size()) {
    const size_t comma = s.find(',', pos);
    const std::string item = s.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    int v = 0;
    try {
      v = std::stoi(item);
    } catch (const std::exception&) {
      throw UsageError("bench model: --batch needs comma-separated positive integers, got '" + s + "'");
    }
    if (v < 1) throw UsageError("bench model: batch sizes must be >= 1");
    out.push_back(v);
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return out;
}

// The weights (or none) and the config of a benchmark: from the file (model::open_weights, which checks its kind
// against the network benchmarked), or the named preset.
template <class Cfg>
Cfg load_config(const std::string& weights, const std::string& preset, std::unique_ptr<snvc::model::SafeTensors>& st) {
  if (weights.empty()) {
    try {
      return Cfg::preset_named(preset);
    } catch (const snvc::Error& e) {
      throw UsageError(e.what());
    }
  }
  snvc::model::WeightFile w = snvc::model::open_weights(weights);
  constexpr bool main = std::is_same_v<Cfg, snvc::model::MainConfig>;
  if (main) snvc::model::require_kind(w, snvc::model::WeightKind::kMain, "bench model --model main");
  if (!main) snvc::model::require_vernier(w, "bench model --model va; --model main times M");
  st = std::make_unique<snvc::model::SafeTensors>(std::move(w.tensors));
  if constexpr (main)
    return w.main;
  else
    return w.vernier;
}

snvc::vk::ContextOptions context_options(bool timestamps, const std::string& device) {
  snvc::vk::ContextOptions o;
  o.timestamps = timestamps;
  o.device = device;
  return o;
}

// A float32 C-order .npy file (format 1.0) of the given shape, written atomically.
void write_npy(const std::string& path, std::span<const float> data, const std::vector<size_t>& shape) {
  std::string dims;
  for (size_t d : shape) dims += std::to_string(d) + ",";
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + dims + "), }";
  header.append(63 - (10 + header.size()) % 64, ' ');  // magic + version + length (10 bytes) + header: 64-aligned
  header += '\n';
  std::string out("\x93NUMPY\x01\x00", 8);
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>(header.size() >> 8);
  out += header;
  out.append(reinterpret_cast<const char*>(data.data()), data.size() * sizeof(float));
  snvc::util::write_atomically(path, out);
}

// A float32 C-order .npy file (what write_npy and numpy.save write): its shape and values. Errors name the file.
std::vector<float> read_npy(const std::string& path, std::vector<size_t>& shape) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw snvc::Error("bench model: cannot open " + path);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (bytes.size() < 10 || bytes.compare(0, 6, "\x93NUMPY") != 0)
    throw snvc::Error("bench model: " + path + " is not a .npy file");
  const int major = static_cast<unsigned char>(bytes[6]);
  const size_t len_bytes = major == 1 ? 2 : 4, start = 8 + len_bytes;
  if (bytes.size() < start) throw snvc::Error("bench model: " + path + " is truncated");
  size_t hlen = 0;
  for (size_t i = 0; i < len_bytes; ++i) hlen |= static_cast<size_t>(static_cast<unsigned char>(bytes[8 + i])) << (8 * i);
  if (bytes.size() < start + hlen) throw snvc::Error("bench model: " + path + " is truncated");
  const std::string header = bytes.substr(start, hlen);
  if (header.find("'descr': '<f4'") == std::string::npos || header.find("'fortran_order': False") == std::string::npos)
    throw snvc::Error("bench model: " + path + " is not a little-endian float32 C-order array");
  const size_t a = header.find("'shape': ("), b = header.find(')', a);
  if (a == std::string::npos || b == std::string::npos) throw snvc::Error("bench model: " + path + " has no shape");
  shape.clear();
  size_t count = 1;
  for (size_t i = a + 10; i < b;) {
    while (i < b && (header[i] == ' ' || header[i] == ',')) ++i;
    if (i >= b) break;
    size_t used = 0;
    const unsigned long d = std::stoul(header.substr(i, b - i), &used);
    shape.push_back(d);
    count *= d;
    i += used;
  }
  if (bytes.size() - start - hlen != count * sizeof(float))
    throw snvc::Error("bench model: " + path + " holds " + std::to_string(bytes.size() - start - hlen) +
                      " data bytes, its shape needs " + std::to_string(count * sizeof(float)));
  std::vector<float> v(count);
  std::memcpy(v.data(), bytes.data() + start + hlen, count * sizeof(float));
  return v;
}

// The inputs --save-inputs wrote (left/right_crops [N,3,S,S], left/right_grid [N,P,2]), checked against the config
// and repeated cyclically up to n proposals.
snvc::refine::SampleInputs load_inputs(const snvc::model::Config& cfg, const std::string& dir, int n) {
  snvc::refine::SampleInputs in;
  const size_t S = static_cast<size_t>(cfg.crop), P = static_cast<size_t>(cfg.grid[0]) * cfg.grid[1] * cfg.grid[2];
  const char* names[2] = {"left", "right"};
  size_t count = 0;
  for (int v = 0; v < 2; ++v) {
    std::vector<size_t> cs, gs;
    const std::string cp = dir + "/" + names[v] + "_crops.npy", gp = dir + "/" + names[v] + "_grid.npy";
    auto crops = read_npy(cp, cs);
    auto grid = read_npy(gp, gs);
    if (cs.size() != 4 || cs[0] < 1 || cs[1] != 3 || cs[2] != S || cs[3] != S)
      throw snvc::Error("bench model: " + cp + " must be [N, 3, " + std::to_string(S) + ", " + std::to_string(S) +
                        "] for this model");
    if (gs.size() != 3 || gs[0] != cs[0] || gs[1] != P || gs[2] != 2)
      throw snvc::Error("bench model: " + gp + " must be [" + std::to_string(cs[0]) + ", " + std::to_string(P) + ", 2]");
    if (v == 1 && cs[0] != count) throw snvc::Error("bench model: the left and right inputs in " + dir + " differ in N");
    count = cs[0];
    for (const float x : grid)
      if (!std::isfinite(x)) throw snvc::Error("bench model: " + gp + " holds a non-finite value");
    const size_t ce = 3 * S * S, ge = P * 2;
    for (int i = 0; i < n; ++i) {
      const size_t k = static_cast<size_t>(i) % count;
      in.crops[v].insert(in.crops[v].end(), crops.begin() + k * ce, crops.begin() + (k + 1) * ce);
      in.grids[v].insert(in.grids[v].end(), grid.begin() + k * ge, grid.begin() + (k + 1) * ge);
    }
  }
  in.distinct = static_cast<int>(std::min<size_t>(count, n));
  return in;
}

// Device memory the network holds now, per pool (MiB): what its weights, activations and staging buffers take.
nlohmann::json device_memory(snvc::vk::Context& ctx) {
  using snvc::vk::PoolKind;
  auto mib = [&](PoolKind k) { return ctx.pools().stats(k).used_bytes / 1048576.0; };
  const double w = mib(PoolKind::kWeights), a = mib(PoolKind::kActivations), s = mib(PoolKind::kStaging);
  std::fprintf(stderr, "  device memory held: %.1f MiB (weights %.1f, activations %.1f, staging %.1f)\n", w + a + s, w,
               a, s);
  return {{"total_mib", w + a + s}, {"weights_mib", w}, {"activations_mib", a}, {"staging_mib", s}};
}

// Per-layer table of a network's mean device times (label -> ms), slowest first: JSON rows, printed when asked.
// Convolutions carry their shape and GFLOP/s (net.layer_costs()); their input re-layout is the "<label>.pack" row.
nlohmann::json layer_table(const std::map<std::string, double>& layer_ms,
                           const std::map<std::string, snvc::model::LayerCost>& costs, int reps, bool print) {
  std::vector<std::pair<double, std::string>> rows;
  double total = 0;
  for (const auto& [k, v] : layer_ms) rows.push_back({v, k}), total += v;
  std::sort(rows.rbegin(), rows.rend());
  if (print) {
    std::printf("  per layer (device timestamps, mean over %d runs; sum %.1f ms):\n", reps, total);
    std::printf("    %-44s %-44s %9s %8s %6s\n", "layer", "shape (x batch)", "ms", "GFLOP/s", "share");
  }
  nlohmann::json out = nlohmann::json::array();
  for (const auto& [v, k] : rows) {
    nlohmann::json row{{"name", k}, {"ms", v}};
    const auto it = costs.find(k);
    char gf[32] = "-";
    if (it != costs.end()) {
      const double gflop = 2 * it->second.macs * 1e-9;
      row["shape"] = it->second.shape, row["gflop"] = gflop, row["gflops"] = gflop / (v * 1e-3);
      std::snprintf(gf, sizeof gf, "%.1f", gflop / (v * 1e-3));
    }
    if (print)
      std::printf("    %-44s %-44s %9.2f %8s %5.1f%%\n", k.c_str(), it == costs.end() ? "" : it->second.shape.c_str(), v,
                  gf, 100 * v / total);
    out.push_back(row);
  }
  return out;
}

// The main-scale network M, one frame per run: random normalised images, KITTI's usual camera (P2 of the
// object benchmark's first calibration, f_u 721.5 px, baseline 0.54 m) scaled to the config's input, so the world
// grid samples the volumes as on real frames.
int bench_main(const std::string& weights, const std::string& preset, int reps, bool per_layer,
               const std::string& json_path, const std::string& device) {
  std::unique_ptr<snvc::model::SafeTensors> st;
  const auto cfg = load_config<snvc::model::MainConfig>(weights, preset, st);
  snvc::vk::Context ctx(context_options(per_layer, device));
  const auto g = cfg.grid_zyx();
  std::printf("device: %s; model: main-scale M %s (input %dx%d, %d depth planes, world grid %dx%dx%d, %s)%s\n",
              ctx.info().name.c_str(), cfg.preset.c_str(), cfg.input_hw[0], cfg.input_hw[1], cfg.depth_planes, g[0],
              g[1], g[2], cfg.norm.c_str(), st ? "" : ", synthesised weights");
  const auto tb = std::chrono::steady_clock::now();
  std::unique_ptr<snvc::model::MainNet> net = st ? std::make_unique<snvc::model::MainNet>(ctx, cfg, *st, 1)
                                                 : std::make_unique<snvc::model::MainNet>(ctx, cfg, 1u, 1);
  const double build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - tb).count();
  const auto pk = net->activation_peak();
  std::string live;
  for (size_t i = 0; i < pk.live.size() && i < 6; ++i)
    live += (i ? ", " : "") + pk.live[i].first + " " + std::to_string(pk.live[i].second >> 20) + " MiB";
  std::fprintf(stderr, "built in %.1f s (activation arena %.1f MiB, %zu dispatches); peak of live activations %.1f MiB: "
               "%s; warming up...\n", build_s, net->arena_bytes() / 1048576.0, net->dispatches(), pk.bytes / 1048576.0,
               live.c_str());
  Eigen::Matrix<double, 3, 4> P2;
  P2 << 721.5377, 0, 609.5593, 44.85728, 0, 721.5377, 172.854, 0.2163791, 0, 0, 1, 0.002745884;
  P2.row(0) *= cfg.image_scale;
  P2.row(1) *= cfg.image_scale;
  const double fub = P2(0, 0) * 0.5371657;
  const auto geo = snvc::model::main_geometry(cfg, P2, fub);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-2, 2);
  std::vector<float> left(static_cast<size_t>(3) * cfg.input_hw[0] * cfg.input_hw[1]), right(left.size());
  for (auto* v : {&left, &right})
    for (auto& x : *v) x = u(rng);
  const auto tw = std::chrono::steady_clock::now();
  net->run(left, right, {geo});
  const double first_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - tw).count();
  std::vector<double> ms;
  std::map<std::string, double> layer_ms;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    net->run(left, right, {geo});
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    for (const auto& t : net->timings()) layer_ms[t.label] += t.ms / reps;
  }
  const double med = median(ms), gflop = 2 * net->macs() * 1e-9;
  std::printf("%14s %12s %12s %10s %10s %12s %12s %10s\n", "ms/frame", "min ms", "max ms", "GFLOP", "GFLOP/s",
              "arena MiB", "first run ms", "dispatches");
  std::printf("%14.1f %12.1f %12.1f %10.1f %10.1f %12.1f %12.1f %10zu\n", med, *std::min_element(ms.begin(), ms.end()),
              *std::max_element(ms.begin(), ms.end()), gflop, gflop / (med * 1e-3), net->arena_bytes() / 1048576.0,
              first_ms, net->dispatches());
  const nlohmann::json mem = device_memory(ctx);
  const nlohmann::json layers = layer_table(layer_ms, net->layer_costs(), reps, per_layer);
  if (!json_path.empty()) {
    nlohmann::json report{{"device", ctx.info().name}, {"driver", ctx.info().driver}, {"model", "snvc-m"},
                          {"config", nlohmann::json::parse(cfg.to_json())},
                          {"weights", st ? weights : std::string("synthesised")}, {"reps", reps},
                          {"ms_per_frame", med}, {"runs_ms", ms}, {"gflop", gflop}, {"gflops", gflop / (med * 1e-3)},
                          {"arena_mib", net->arena_bytes() / 1048576.0}, {"live_peak_mib", pk.bytes / 1048576.0},
                          {"dispatches", net->dispatches()}, {"build_s", build_s}, {"first_run_ms", first_ms},
                          {"device_memory", mem}, {"layers", layers}};
    snvc::util::write_atomically(json_path, report.dump(2) + "\n");
    std::fprintf(stderr, "wrote %s\n", json_path.c_str());
  }
  return 0;
}

int bench_model(const std::vector<std::string>& args) {
  std::string weights, preset;
  std::string batches = "1";
  int reps = 3;
  bool per_layer = false, no_run = false;
  std::string json_path, device, model = "va", sample_data, save_inputs, load_dir;
  for (size_t i = 0; i < args.size(); ++i) {
    auto value = [&]() -> const std::string& {
      if (i + 1 >= args.size()) throw UsageError("bench model: " + args[i] + " needs a value");
      return args[++i];
    };
    if (args[i] == "--model") {
      model = value();
      if (model != "va" && model != "main") throw UsageError("bench model: --model is va or main, got '" + model + "'");
      continue;
    }
    if (args[i] == "--json") {
      json_path = value();
      continue;
    }
    if (args[i] == "--device") {
      device = value();
      continue;
    }
    if (args[i] == "--weights") weights = value();
    else if (args[i] == "--preset") preset = value();
    else if (args[i] == "--inputs") sample_data = value();
    else if (args[i] == "--save-inputs") save_inputs = value();
    else if (args[i] == "--load-inputs") load_dir = value();
    else if (args[i] == "--no-run") no_run = true;
    else if (args[i] == "--batch") batches = value();
    else if (args[i] == "--reps") reps = std::max(1, parse_int("--reps", value()));
    else if (args[i] == "--per-layer") per_layer = true;
    else throw UsageError("bench model: unknown argument '" + args[i] + "' (see snvc bench --help)");
  }
  if (weights.empty() == preset.empty()) throw UsageError("bench model: give exactly one of --weights FILE or --preset NAME");
  if (no_run && save_inputs.empty()) throw UsageError("bench model: --no-run only goes with --save-inputs DIR");
  if (!sample_data.empty() && !load_dir.empty())
    throw UsageError("bench model: give --inputs DIR or --load-inputs DIR, not both");
  if (model == "main") {
    if (batches != "1") throw UsageError("bench model: --model main runs one frame per run (no --batch)");
    if (!sample_data.empty() || !load_dir.empty() || !save_inputs.empty())
      throw UsageError("bench model: --inputs, --load-inputs and --save-inputs are for V-A (--model va)");
    return bench_main(weights, preset, reps, per_layer, json_path, device);
  }
  std::unique_ptr<snvc::model::SafeTensors> st;
  const auto cfg = load_config<snvc::model::Config>(weights, preset, st);
  snvc::vk::Context ctx(context_options(per_layer, device));
  nlohmann::json report{{"device", ctx.info().name}, {"driver", ctx.info().driver},
                        {"config", nlohmann::json::parse(cfg.to_json())},
                        {"weights", st ? weights : std::string("synthesised")}, {"reps", reps},
                        {"batches", nlohmann::json::array()}};
  std::printf("device: %s; model: %s (crop %d, grid %dx%dx%d, HRNet-W%d, dim %d, %s)%s\n", ctx.info().name.c_str(),
              cfg.preset.c_str(), cfg.crop, cfg.grid[0], cfg.grid[1], cfg.grid[2], cfg.hrnet_width, cfg.dim,
              cfg.norm.c_str(), st ? "" : ", synthesised weights");
  std::printf("%6s %14s %12s %12s %12s %10s %12s %10s\n", "batch", "ms/proposal", "median ms", "min ms", "max ms",
              "GFLOP/s", "arena MiB", "dispatches");
  const auto batch_list = parse_batches(batches);
  const int most = *std::max_element(batch_list.begin(), batch_list.end());
  // Real crops and grids (the Car labels of the sample frames, as snvc refine builds them, or what an earlier
  // --save-inputs wrote), cycled to the batch.
  snvc::refine::SampleInputs inputs;
  if (!load_dir.empty()) {
    inputs = load_inputs(cfg, load_dir, most);
    std::printf("inputs: %d proposals read from %s (repeated up to the batch)\n", inputs.distinct, load_dir.c_str());
    report["inputs"] = {{"loaded", load_dir}, {"boxes", inputs.distinct}};
  } else {
    if (sample_data.empty()) sample_data = snvc::cli::shipped_sample_data();
    inputs = snvc::cli::bench_inputs_from_frames(cfg, sample_data, most);
    std::printf("inputs: %d Car boxes of %d frames of %s (crops and grids as snvc refine builds them; repeated up "
                "to the batch)\n", inputs.distinct, inputs.frames, sample_data.c_str());
    report["inputs"] = {{"folder", sample_data}, {"boxes", inputs.distinct}, {"frames", inputs.frames}};
  }
  if (!save_inputs.empty()) {
    // The peers' benchmark (tools/bench/bench_peers.py) feeds exactly these to PyTorch and ONNX Runtime.
    std::filesystem::create_directories(save_inputs);
    const size_t n = inputs.crops[0].size() / (3 * static_cast<size_t>(cfg.crop) * cfg.crop);
    const size_t P = static_cast<size_t>(cfg.grid[0]) * cfg.grid[1] * cfg.grid[2];
    const char* names[2] = {"left", "right"};
    for (int v = 0; v < 2; ++v) {
      write_npy(save_inputs + "/" + names[v] + "_crops.npy", inputs.crops[v],
                {n, 3, static_cast<size_t>(cfg.crop), static_cast<size_t>(cfg.crop)});
      write_npy(save_inputs + "/" + names[v] + "_grid.npy", inputs.grids[v], {n, P, 2});
    }
    std::fprintf(stderr, "wrote the inputs of %zu proposals to %s\n", n, save_inputs.c_str());
    if (no_run) return 0;
  }
  for (int batch : batch_list) {
    const auto tb = std::chrono::steady_clock::now();
    std::unique_ptr<snvc::model::VernierNet> net =
        st ? std::make_unique<snvc::model::VernierNet>(ctx, cfg, *st, batch)
           : std::make_unique<snvc::model::VernierNet>(ctx, cfg, 1u, batch);
    std::fprintf(stderr, "batch %d: built in %.1f s (activation arena %.1f MiB, %zu dispatches); warming up...\n", batch,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - tb).count(),
                 net->arena_bytes() / 1048576.0, net->dispatches());
    {
      const auto pk = net->activation_peak();
      std::string live;
      for (size_t i = 0; i < pk.live.size() && i < 6; ++i)
        live += (i ? ", " : "") + pk.live[i].first + " " + std::to_string(pk.live[i].second >> 20) + " MiB";
      std::fprintf(stderr, "  peak of live activations %.1f MiB: %s\n", pk.bytes / 1048576.0, live.c_str());
    }
    const size_t crop = static_cast<size_t>(batch) * 3 * cfg.crop * cfg.crop;
    const size_t grid = static_cast<size_t>(batch * net->points() * 2);
    const std::span<const float> lc(inputs.crops[0].data(), crop), rc(inputs.crops[1].data(), crop),
        lg(inputs.grids[0].data(), grid), rg(inputs.grids[1].data(), grid);
    const double build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - tb).count();
    const auto tw = std::chrono::steady_clock::now();
    net->run(lc, rc, lg, rg);  // warm-up (the driver compiles the shaders at their first dispatch)
    const double first_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - tw).count();
    std::fprintf(stderr, "  first run %.1f ms (%.1f ms from the start of the build)\n", first_ms,
                 std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - tb).count());
    std::vector<double> ms;
    std::map<std::string, double> layer_ms;
    for (int r = 0; r < reps; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      net->run(lc, rc, lg, rg);
      ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      for (const auto& t : net->timings()) layer_ms[t.label] += t.ms / reps;
    }
    const double med = median(ms);
    std::printf("%6d %14.1f %12.1f %12.1f %12.1f %10.1f %12.1f %10zu\n", batch, med / batch, med,
                *std::min_element(ms.begin(), ms.end()), *std::max_element(ms.begin(), ms.end()),
                2 * net->macs() * 1e-9 / (med * 1e-3), net->arena_bytes() / 1048576.0, net->dispatches());
    const nlohmann::json layers = layer_table(layer_ms, net->layer_costs(), reps, false);
    report["batches"].push_back({{"batch", batch}, {"ms_per_proposal", med / batch}, {"median_ms", med},
                                 {"min_ms", *std::min_element(ms.begin(), ms.end())},
                                 {"max_ms", *std::max_element(ms.begin(), ms.end())}, {"runs_ms", ms},
                                 {"gflop", 2 * net->macs() * 1e-9}, {"gflops", 2 * net->macs() * 1e-9 / (med * 1e-3)},
                                 {"arena_mib", net->arena_bytes() / 1048576.0},
                                 {"live_peak_mib", net->activation_peak().bytes / 1048576.0},
                                 {"dispatches", net->dispatches()}, {"build_s", build_s}, {"first_run_ms", first_ms},
                                 {"device_memory", device_memory(ctx)}, {"layers", layers}});
    if (per_layer) layer_table(layer_ms, net->layer_costs(), reps, true);
    std::fflush(stdout);
  }
  if (!json_path.empty()) {
    snvc::util::write_atomically(json_path, report.dump(2) + "\n");
    std::fprintf(stderr, "wrote %s\n", json_path.c_str());
  }
  return 0;
}

int run_bench(const std::vector<std::string>& args);

int run(const std::vector<std::string>& args) {
  try {
    return run_bench(args);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "snvc bench: %s\n", e.what());
    return 2;
  }
}

int run_bench(const std::vector<std::string>& args) {
  if (args.empty() || snvc::cli::wants_help(args)) {
    std::printf(
        "usage: snvc bench ops [--reps N] [--filter TEXT] [--per-dispatch] [--conv both|direct|winograd]\n"
        "                      [--winograd-tile M] [--winograd-tile-y MY]\n"
        "       snvc bench model (--weights FILE | --preset paper|tiny) [--batch 1,4,16] [--reps N] [--per-layer]\n"
        "                        [--inputs DIR | --load-inputs DIR] [--save-inputs DIR [--no-run]] [--device D]\n"
        "                        [--json FILE]\n"
        "       snvc bench model --model main (--weights FILE | --preset tiny|S|D) [--reps N] [--per-layer]\n"
        "                        [--device D] [--json FILE]\n\n"
        "ops: times the model's heavy convolution shapes on the selected device (SNVC_DEVICE) and prints the median\n"
        "and minimum wall time (submit + wait) over N runs (default 5) after a warm-up run, and GFLOP/s (2 x MACs;\n"
        "a transposed conv counts only its non-zero MACs). --filter keeps the cases whose name contains TEXT;\n"
        "--per-dispatch adds each dispatch's device time (timestamp queries) of the last run. --conv: each case\n"
        "direct, with Winograd F(m, r) along x where the layer allows it (its row named \"W m\"; GFLOP/s counted in\n"
        "the direct conv's FLOPs), or both (default); --winograd-tile M sets m (default 6 for 5 taps, else 4;\n"
        "F(m, r) needs m + r <= 11); --winograd-tile-y MY transforms along y as well, F(MY, r_y) (\"xY MY\"; stride\n"
        "and dilation 1 along y, MY + r_y <= 9; default 0: along x only). The networks (bench model, and every command) use Winograd where a layer\n"
        "allows it (7-tap 3D convs of >= 64 -> >= 32 channels along y as well); SNVC_CONV=direct makes every conv\n"
        "direct.\n\n"
        "model: the whole V-A network for each batch size (default 1), after a warm-up run: time per proposal,\n"
        "median/min/max of N runs (default 3) of the recorded command buffer including uploads, GFLOP/s of its\n"
        "convolutions, the activation arena, the device memory held (weights, activations, staging) and the\n"
        "dispatch count. Inputs: the crops and grid coordinates of real boxes, the Car labels of the KITTI split\n"
        "folder --inputs DIR (default: the bundled sample, tests/data/sample/training) built as snvc refine builds\n"
        "them, repeated up to the batch; --save-inputs DIR also writes them as .npy (left/right_crops [N,3,S,S],\n"
        "left/right_grid [N,P,2], N = the largest batch) for the peers' benchmark; --load-inputs DIR reads such\n"
        "files instead (checked against the model; repeated up to the batch); --no-run only writes them. --preset\n"
        "synthesises weights (same cost as real ones). --per-layer adds device timestamps per layer (sorted by\n"
        "time; convolutions with their shape and GFLOP/s, their input re-layout as the .pack row). --device picks the\n"
        "Vulkan device (index or name substring, as SNVC_DEVICE). --json FILE also writes every figure, the runs and\n"
        "the per-layer times as JSON.\n\n"
        "model --model main: the main-scale network M (snvc detect's model), one frame per run: random images,\n"
        "KITTI's usual camera scaled to the config's input; time per frame, GFLOP/s, the activation arena and the\n"
        "largest live activations (stderr), and with --per-layer the table per dispatch. Presets tiny (R-tiny), S\n"
        "(SNVC's 60 m range) and D (DSGN's car model, a GPU configuration: minutes per frame on lavapipe).\n");
    return args.empty() ? 2 : 0;
  }
  if (args[0] == "ops") return bench_ops({args.begin() + 1, args.end()});
  if (args[0] == "model") return bench_model({args.begin() + 1, args.end()});
  throw UsageError("bench: unknown target '" + args[0] + "' (available: ops, model)");
}

snvc::cli::Register reg{{"bench", "time the engine's kernels (bench ops) or the whole network (bench model)", run}};

}  // namespace
