// `snvc bench ops`: time and GFLOP/s of the model's heavy layer shapes on the selected device.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "command.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/conv.hpp"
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
      {"deconv3d 3^3 64->64 8x32x48 ->16x64x96", de, {1, 64, 8, 32, 48}},
      {"conv2d 3x3 64->64  on 128x192", conv(2, 64, 64, 3, 1, 1), {1, 64, 128, 192}},
      {"conv2d 3x3 256->64 on 128x192", conv(2, 256, 64, 3, 1, 1), {1, 256, 128, 192}},
  };
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

int bench_ops(const std::vector<std::string>& args) {
  int reps = 5;
  std::string filter;
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--reps" && i + 1 < args.size()) reps = std::max(1, std::stoi(args[++i]));
    else if (args[i] == "--filter" && i + 1 < args.size()) filter = args[++i];
    else throw snvc::Error("bench ops: unknown argument '" + args[i] + "' (see snvc bench --help)");
  }
  snvc::vk::ContextOptions o;
  snvc::vk::Context ctx(o);
  std::printf("device: %s (%s)\n", ctx.info().name.c_str(), ctx.info().driver.c_str());
  std::printf("%-42s %10s %10s %10s %9s %10s\n", "op", "median ms", "min ms", "GFLOP", "GFLOP/s", "startup ms");
  double first_total = 0;
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-1, 1);
  for (const auto& c : heavy_cases()) {
    if (!filter.empty() && c.name.find(filter) == std::string::npos) continue;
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
                *std::min_element(ms.begin(), ms.end()), gflop, gflop / (med * 1e-3), first_ms - med);
    std::fflush(stdout);
  }
  std::printf("(time = submit + wait of one recorded command buffer incl. the input re-layout; median of %d runs "
              "after a warm-up)\n", reps);
  std::printf("startup: %zu pipelines created in %.1f ms; first-run overhead (creation + JIT) %.1f ms in total; "
              "pipeline cache %s (%zu bytes loaded)\n",
              ctx.pipelines().size(), ctx.pipelines().total_create_ms(), first_total,
              ctx.pipelines().cache_file().c_str(), ctx.pipelines().loaded_bytes());
  return 0;
}

int run(const std::vector<std::string>& args) {
  if (args.empty() || snvc::cli::wants_help(args)) {
    std::printf(
        "usage: snvc bench ops [--reps N] [--filter TEXT]\n\n"
        "Times the model's heavy convolution shapes on the selected device (SNVC_DEVICE) and prints the median and\n"
        "minimum wall time (submit + wait) over N runs (default 5) after a warm-up run, and GFLOP/s (2 x MACs; a\n"
        "transposed conv counts only its non-zero MACs). --filter keeps the cases whose name contains TEXT.\n");
    return args.empty() ? 2 : 0;
  }
  if (args[0] == "ops") return bench_ops({args.begin() + 1, args.end()});
  throw snvc::Error("bench: unknown target '" + args[0] + "' (available: ops)");
}

snvc::cli::Register reg{{"bench", "time the engine's kernels (bench ops)", run}};

}  // namespace
