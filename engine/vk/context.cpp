#include "snvc/vk/context.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <utility>

#include "snvc/error.hpp"
#include "snvc/vk/memory.hpp"
#include "snvc/vk/pipeline.hpp"

namespace snvc::vk {

const char* result_name(VkResult r) {
  switch (r) {
#define R(x) case x: return #x;
    R(VK_SUCCESS) R(VK_NOT_READY) R(VK_TIMEOUT) R(VK_INCOMPLETE) R(VK_ERROR_OUT_OF_HOST_MEMORY)
    R(VK_ERROR_OUT_OF_DEVICE_MEMORY) R(VK_ERROR_INITIALIZATION_FAILED) R(VK_ERROR_DEVICE_LOST)
    R(VK_ERROR_MEMORY_MAP_FAILED) R(VK_ERROR_LAYER_NOT_PRESENT) R(VK_ERROR_EXTENSION_NOT_PRESENT)
    R(VK_ERROR_FEATURE_NOT_PRESENT) R(VK_ERROR_INCOMPATIBLE_DRIVER) R(VK_ERROR_TOO_MANY_OBJECTS)
    R(VK_ERROR_FORMAT_NOT_SUPPORTED) R(VK_ERROR_FRAGMENTED_POOL) R(VK_ERROR_OUT_OF_POOL_MEMORY)
    R(VK_ERROR_INVALID_SHADER_NV) R(VK_ERROR_UNKNOWN)
#undef R
    default: return "VK_RESULT_UNKNOWN";
  }
}

void check(VkResult r, const char* call) {
  if (r == VK_SUCCESS) return;
  std::string msg = std::string(call) + " failed: " + result_name(r) + " (" + std::to_string(static_cast<int>(r)) + ")";
  if (r == VK_ERROR_DEVICE_LOST) msg += ": the Vulkan device was lost (driver reset or crash); results are invalid";
  if (r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY)
    msg += ": out of memory; try fewer proposals per batch or a smaller preset";
  throw Error(msg);
}

namespace {

const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

bool layer_available(const char* name) {
  uint32_t n = 0;
  vkEnumerateInstanceLayerProperties(&n, nullptr);
  std::vector<VkLayerProperties> layers(n);
  vkEnumerateInstanceLayerProperties(&n, layers.data());
  return std::any_of(layers.begin(), layers.end(), [&](const auto& l) { return std::strcmp(l.layerName, name) == 0; });
}

bool instance_extension_available(const char* name) {
  uint32_t n = 0;
  vkEnumerateInstanceExtensionProperties(nullptr, &n, nullptr);
  std::vector<VkExtensionProperties> ext(n);
  vkEnumerateInstanceExtensionProperties(nullptr, &n, ext.data());
  return std::any_of(ext.begin(), ext.end(), [&](const auto& e) { return std::strcmp(e.extensionName, name) == 0; });
}

bool device_extension_available(VkPhysicalDevice pd, const char* name) {
  uint32_t n = 0;
  vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, nullptr);
  std::vector<VkExtensionProperties> ext(n);
  vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, ext.data());
  return std::any_of(ext.begin(), ext.end(), [&](const auto& e) { return std::strcmp(e.extensionName, name) == 0; });
}

VkBool32 VKAPI_PTR on_validation_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                         VkDebugUtilsMessageTypeFlagsEXT, const VkDebugUtilsMessengerCallbackDataEXT* d,
                                         void* user) {
  if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT)
    static_cast<Context*>(user)->add_validation_message(d->pMessage ? d->pMessage : "(no message)");
  return VK_FALSE;
}

VkInstance make_instance(bool validation, VkDebugUtilsMessengerCreateInfoEXT* dbg) {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "snvc";
  app.pEngineName = "snvc";
  app.apiVersion = VK_API_VERSION_1_1;
  VkInstanceCreateInfo ci{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ci.pApplicationInfo = &app;
  std::vector<const char*> layers, exts;
  if (validation) {
    layers.push_back(kValidationLayer);
    exts.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    ci.pNext = dbg;
  }
  ci.enabledLayerCount = static_cast<uint32_t>(layers.size());
  ci.ppEnabledLayerNames = layers.data();
  ci.enabledExtensionCount = static_cast<uint32_t>(exts.size());
  ci.ppEnabledExtensionNames = exts.data();
  VkInstance inst = VK_NULL_HANDLE;
  VkResult r = vkCreateInstance(&ci, nullptr, &inst);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED)
    throw Error(std::string("no Vulkan driver found (vkCreateInstance: ") + result_name(r) +
                "); install mesa-vulkan-drivers for the CPU device (lavapipe)");
  check(r, "vkCreateInstance");
  return inst;
}

const char* type_name(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
  }
}

int type_rank(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 0;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 1;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 3;
    default: return 4;
  }
}

int compute_queue_family(VkPhysicalDevice pd) {
  uint32_t n = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, nullptr);
  std::vector<VkQueueFamilyProperties> q(n);
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, q.data());
  for (uint32_t i = 0; i < n; ++i)
    if (q[i].queueFlags & VK_QUEUE_COMPUTE_BIT) return static_cast<int>(i);
  return -1;
}

DeviceInfo describe(VkPhysicalDevice pd, uint32_t index) {
  DeviceInfo d;
  d.index = index;
  VkPhysicalDeviceSubgroupProperties sg{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceSubgroupSizeControlPropertiesEXT sgc{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_PROPERTIES_EXT};
  VkPhysicalDeviceDriverProperties drv{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  const bool has_sgc = device_extension_available(pd, VK_EXT_SUBGROUP_SIZE_CONTROL_EXTENSION_NAME);
  const bool has_drv = device_extension_available(pd, VK_KHR_DRIVER_PROPERTIES_EXTENSION_NAME);
  VkPhysicalDeviceIDProperties id{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ID_PROPERTIES};
  VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  p2.pNext = &sg;
  sg.pNext = &id;
  void** tail = &id.pNext;
  if (has_sgc) { *tail = &sgc; tail = &sgc.pNext; }
  if (has_drv) { *tail = &drv; tail = &drv.pNext; }
  vkGetPhysicalDeviceProperties2(pd, &p2);
  const auto& p = p2.properties;
  d.name = p.deviceName;
  d.vk_type = p.deviceType;
  d.type = type_name(p.deviceType);
  d.api_version = p.apiVersion;
  std::memcpy(d.uuid, id.deviceUUID, VK_UUID_SIZE);
  d.driver = has_drv ? std::string(drv.driverName) + " " + drv.driverInfo : "driver " + std::to_string(p.driverVersion);
  d.max_storage_buffer_range = p.limits.maxStorageBufferRange;
  d.max_texel_buffer_elements = p.limits.maxTexelBufferElements;
  d.max_shared_memory = p.limits.maxComputeSharedMemorySize;
  d.max_workgroup_invocations = p.limits.maxComputeWorkGroupInvocations;
  d.max_push_constants = p.limits.maxPushConstantsSize;
  d.subgroup_size = sg.subgroupSize;
  d.subgroup_shuffle = (sg.supportedOperations & VK_SUBGROUP_FEATURE_SHUFFLE_BIT) &&
                       (sg.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT);
  d.subgroup_arithmetic = (sg.supportedOperations & VK_SUBGROUP_FEATURE_ARITHMETIC_BIT) &&
                          (sg.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT);
  if (has_sgc && (sgc.requiredSubgroupSizeStages & VK_SHADER_STAGE_COMPUTE_BIT)) {
    d.min_subgroup_size = sgc.minSubgroupSize;
    d.max_subgroup_size = sgc.maxSubgroupSize;
  }
  const int qf = compute_queue_family(pd);
  if (qf >= 0) {
    uint32_t n = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, nullptr);
    std::vector<VkQueueFamilyProperties> q(n);
    vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, q.data());
    d.timestamps = q[static_cast<size_t>(qf)].timestampValidBits > 0 && p.limits.timestampPeriod > 0;
  }
  d.timestamp_period_ns = p.limits.timestampPeriod;
  VkPhysicalDeviceMemoryProperties mp;
  vkGetPhysicalDeviceMemoryProperties(pd, &mp);
  for (uint32_t i = 0; i < mp.memoryTypeCount; ++i) {
    const auto f = mp.memoryTypes[i].propertyFlags;
    if ((f & VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT) && (f & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT) &&
        (f & VK_MEMORY_PROPERTY_HOST_COHERENT_BIT))
      d.host_visible_device_local = true;
  }
  for (uint32_t i = 0; i < mp.memoryHeapCount; ++i)
    if (mp.memoryHeaps[i].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
      d.device_local_heap = std::max<uint64_t>(d.device_local_heap, mp.memoryHeaps[i].size);
  return d;
}

std::vector<VkPhysicalDevice> physical_devices(VkInstance inst) {
  uint32_t n = 0;
  check(vkEnumeratePhysicalDevices(inst, &n, nullptr), "vkEnumeratePhysicalDevices");
  std::vector<VkPhysicalDevice> pds(n);
  check(vkEnumeratePhysicalDevices(inst, &n, pds.data()), "vkEnumeratePhysicalDevices");
  return pds;
}

// Picks a device: `want` is an index or a case-insensitive substring of the name; empty = by type preference.
uint32_t pick(const std::vector<DeviceInfo>& infos, const std::string& want) {
  if (infos.empty()) throw Error("no Vulkan devices found; install mesa-vulkan-drivers for the CPU device (lavapipe)");
  auto usable = [&](const DeviceInfo& d) { return d.subgroup_shuffle; };
  if (!want.empty()) {
    const bool numeric = std::all_of(want.begin(), want.end(), [](char c) { return c >= '0' && c <= '9'; });
    if (numeric) {
      const unsigned long i = std::stoul(want);
      if (i >= infos.size())
        throw Error("SNVC_DEVICE=" + want + ": only " + std::to_string(infos.size()) + " device(s); see `snvc devices`");
      return static_cast<uint32_t>(i);
    }
    auto lower = [](std::string s) {
      std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
      return s;
    };
    for (const auto& d : infos)
      if (lower(d.name).find(lower(want)) != std::string::npos) return d.index;
    throw Error("SNVC_DEVICE='" + want + "' matches no device name; see `snvc devices`");
  }
  uint32_t best = 0;
  int best_rank = 1 << 30;
  for (const auto& d : infos) {
    const int rank = type_rank(d.vk_type) + (usable(d) ? 0 : 100);
    if (rank < best_rank) best_rank = rank, best = d.index;
  }
  return best;
}

bool env_flag(const char* name, bool fallback) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  return !(std::strcmp(v, "0") == 0 || std::strcmp(v, "false") == 0 || std::strcmp(v, "off") == 0);
}

}  // namespace

std::vector<DeviceInfo> Context::enumerate() {
  VkInstance inst = make_instance(false, nullptr);
  std::vector<DeviceInfo> out;
  try {
    auto pds = physical_devices(inst);
    for (uint32_t i = 0; i < pds.size(); ++i) out.push_back(describe(pds[i], i));
  } catch (...) {
    vkDestroyInstance(inst, nullptr);
    throw;
  }
  vkDestroyInstance(inst, nullptr);
  return out;
}

Context::Context(const ContextOptions& opts) : opts_(opts) {
  bool validation = opts.validation < 0 ? env_flag("SNVC_VALIDATION", false) : opts.validation == 1;
  if (validation && !(layer_available(kValidationLayer) && instance_extension_available(VK_EXT_DEBUG_UTILS_EXTENSION_NAME))) {
    if (opts.validation == 1) throw Error("validation requested but VK_LAYER_KHRONOS_validation is not installed");
    validation = false;
  }
  VkDebugUtilsMessengerCreateInfoEXT dbg{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  dbg.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  dbg.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                    VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  dbg.pfnUserCallback = on_validation_message;
  dbg.pUserData = this;
  instance_ = make_instance(validation, &dbg);
  try {
    if (validation) {
      auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
          vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
      if (create) check(create(instance_, &dbg, nullptr, &messenger_), "vkCreateDebugUtilsMessengerEXT");
    }
    auto pds = physical_devices(instance_);
    std::vector<DeviceInfo> infos;
    for (uint32_t i = 0; i < pds.size(); ++i) infos.push_back(describe(pds[i], i));
    const char* env = std::getenv("SNVC_DEVICE");
    const std::string want = !opts.device.empty() ? opts.device : (env ? env : "");
    const uint32_t chosen = pick(infos, want);
    physical_ = pds[chosen];
    info_ = infos[chosen];
    if (!info_.subgroup_shuffle)
      throw Error("device '" + info_.name + "' lacks subgroup shuffle in compute shaders, which snvc's kernels need");
    const int qf = compute_queue_family(physical_);
    if (qf < 0) throw Error("device '" + info_.name + "' has no compute queue");
    queue_family_ = static_cast<uint32_t>(qf);
    const float prio = 1.0f;
    VkDeviceQueueCreateInfo qi{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    qi.queueFamilyIndex = queue_family_;
    qi.queueCount = 1;
    qi.pQueuePriorities = &prio;
    std::vector<const char*> exts;
    VkPhysicalDeviceSubgroupSizeControlFeaturesEXT sgc{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_FEATURES_EXT};
    VkDeviceCreateInfo di{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
    if (info_.max_subgroup_size > 0) {
      exts.push_back(VK_EXT_SUBGROUP_SIZE_CONTROL_EXTENSION_NAME);
      sgc.subgroupSizeControl = VK_TRUE;
      di.pNext = &sgc;
    }
    di.queueCreateInfoCount = 1;
    di.pQueueCreateInfos = &qi;
    di.enabledExtensionCount = static_cast<uint32_t>(exts.size());
    di.ppEnabledExtensionNames = exts.data();
    check(vkCreateDevice(physical_, &di, nullptr, &device_), "vkCreateDevice");
    vkGetDeviceQueue(device_, queue_family_, 0, &queue_);
    pools_ = std::make_unique<Pools>(*this);
    pipelines_ = std::make_unique<PipelineCache>(*this);
  } catch (...) {
    release();
    throw;
  }
}

Context::~Context() { release(); }

void Context::release() {
  if (device_) vkDeviceWaitIdle(device_);
  pipelines_.reset();
  pools_.reset();
  if (device_) vkDestroyDevice(device_, nullptr);
  device_ = VK_NULL_HANDLE;
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
  }
  messenger_ = VK_NULL_HANDLE;
  if (instance_) vkDestroyInstance(instance_, nullptr);
  instance_ = VK_NULL_HANDLE;
}

uint64_t Context::max_bind_range() const {
  uint64_t r = info_.max_storage_buffer_range;
  if (opts_.max_bind_range) r = std::min(r, opts_.max_bind_range);
  if (opts_.max_storage_range) r = std::min(r, opts_.max_storage_range);
  return r;
}

uint64_t Context::max_texels(uint64_t texel_bytes) const {
  const uint64_t dev = info_.max_texel_buffer_elements;
  return opts_.max_bind_range ? std::min(dev, opts_.max_bind_range / texel_bytes) : dev;
}

std::vector<std::string> Context::take_validation_messages() {
  std::lock_guard<std::mutex> lock(msg_mutex_);
  return std::exchange(messages_, {});
}

void Context::add_validation_message(std::string m) {
  std::lock_guard<std::mutex> lock(msg_mutex_);
  messages_.push_back(std::move(m));
}

}  // namespace snvc::vk
