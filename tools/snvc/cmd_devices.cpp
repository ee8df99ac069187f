// `snvc devices`: every Vulkan device with its type, driver and the limits the engine depends on.
#include <cstdio>
#include <cstdlib>

#include "command.hpp"
#include "snvc/ops/common.hpp"
#include "snvc/vk/context.hpp"

namespace {

int run(const std::vector<std::string>& args) {
  if (snvc::cli::wants_help(args)) {
    std::printf(
        "usage: snvc devices\n\nLists every Vulkan device: index, name, type, driver and the limits snvc depends on.\n"
        "The marked device is the one snvc uses: SNVC_DEVICE (index or name substring) if set, else the first\n"
        "discrete GPU, then integrated, virtual, CPU. \"conv kernels\" says how its convolutions' lanes exchange data:\n"
        "by subgroup shuffle where the device has 4-, 8-, 16- or 32-lane subgroups with shuffles, else through\n"
        "shared memory; SNVC_CONV_EXCHANGE=subgroup|shared|auto overrides (auto: the default). With shuffles and\n"
        "subgroup arithmetic, convs of at most 4 output channels split K across the lanes instead.\n");
    return 0;
  }
  if (!args.empty()) {
    std::fprintf(stderr, "snvc devices: unexpected argument '%s'\n", args[0].c_str());
    return 2;
  }
  const auto devs = snvc::vk::Context::enumerate();
  snvc::vk::ContextOptions o;
  o.validation = 0;
  o.persist_pipeline_cache = false;
  snvc::vk::Context chosen(o);
  snvc::ops::conv_kernel_choice(chosen.info(), 16, std::getenv("SNVC_CONV_EXCHANGE"));  // a bad value: the error, first
  for (const auto& d : devs) {
    const bool sel = d.index == chosen.info().index;
    std::printf("%s[%u] %s\n", sel ? "* " : "  ", d.index, d.name.c_str());
    std::printf("      type %s, driver %s, Vulkan %u.%u.%u\n", d.type.c_str(), d.driver.c_str(),
                VK_API_VERSION_MAJOR(d.api_version), VK_API_VERSION_MINOR(d.api_version),
                VK_API_VERSION_PATCH(d.api_version));
    std::printf("      maxStorageBufferRange %llu MiB, maxTexelBufferElements %llu M, shared memory %u KiB\n",
                static_cast<unsigned long long>(d.max_storage_buffer_range >> 20),
                static_cast<unsigned long long>(d.max_texel_buffer_elements >> 20), d.max_shared_memory >> 10);
    std::printf("      max workgroup invocations %u, push constants %u B, subgroup size %u", d.max_workgroup_invocations,
                d.max_push_constants, d.subgroup_size);
    if (d.max_subgroup_size) std::printf(" (selectable %u..%u)", d.min_subgroup_size, d.max_subgroup_size);
    std::printf(", shuffle %s\n", d.subgroup_shuffle ? "yes" : "no");
    const auto kc = snvc::ops::conv_kernel_choice(d, 16, std::getenv("SNVC_CONV_EXCHANGE"));
    if (kc.shared)
      std::printf("      conv kernels: lanes exchange through shared memory (rows of 8, 16 or 32 by output channels)\n");
    else
      std::printf("      conv kernels: lanes exchange by subgroup shuffle (%u lanes)%s\n", kc.width,
                  snvc::ops::conv_kernel_choice(d, 1, std::getenv("SNVC_CONV_EXCHANGE")).sum_k
                      ? "; at most 4 output channels: lanes split K, summed by subgroupAdd"
                      : "");
    std::printf("      timestamps %s", d.timestamps ? "yes" : "no");
    if (d.timestamps) std::printf(" (%.3g ns/tick)", d.timestamp_period_ns);
    std::printf(", host-visible device memory %s, device-local heap %llu MiB\n", d.host_visible_device_local ? "yes" : "no",
                static_cast<unsigned long long>(d.device_local_heap >> 20));
  }
  if (const char* e = std::getenv("SNVC_DEVICE"); e && *e) std::printf("(SNVC_DEVICE=%s)\n", e);
  return 0;
}

snvc::cli::Register reg{{"devices", "list Vulkan devices and the limits snvc depends on", run}};

}  // namespace
