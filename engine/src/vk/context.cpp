// Instance, validation, device choice and the logical device.
#include <caustica/vk/context.hpp>
#include "vk/struct.hpp"
#include <caustica/vk/memory.hpp>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>

#include <fmt/format.h>

namespace caustica::vk {

// ---------------------------------------------------------------------------------------------
// Errors

std::string resultName(VkResult result) {
    switch (result) {
#define CAUSTICA_RESULT(r) \
    case r:                \
        return #r;
        CAUSTICA_RESULT(VK_SUCCESS)
        CAUSTICA_RESULT(VK_NOT_READY)
        CAUSTICA_RESULT(VK_TIMEOUT)
        CAUSTICA_RESULT(VK_EVENT_SET)
        CAUSTICA_RESULT(VK_EVENT_RESET)
        CAUSTICA_RESULT(VK_INCOMPLETE)
        CAUSTICA_RESULT(VK_ERROR_OUT_OF_HOST_MEMORY)
        CAUSTICA_RESULT(VK_ERROR_OUT_OF_DEVICE_MEMORY)
        CAUSTICA_RESULT(VK_ERROR_INITIALIZATION_FAILED)
        CAUSTICA_RESULT(VK_ERROR_DEVICE_LOST)
        CAUSTICA_RESULT(VK_ERROR_MEMORY_MAP_FAILED)
        CAUSTICA_RESULT(VK_ERROR_LAYER_NOT_PRESENT)
        CAUSTICA_RESULT(VK_ERROR_EXTENSION_NOT_PRESENT)
        CAUSTICA_RESULT(VK_ERROR_FEATURE_NOT_PRESENT)
        CAUSTICA_RESULT(VK_ERROR_INCOMPATIBLE_DRIVER)
        CAUSTICA_RESULT(VK_ERROR_TOO_MANY_OBJECTS)
        CAUSTICA_RESULT(VK_ERROR_FORMAT_NOT_SUPPORTED)
        CAUSTICA_RESULT(VK_ERROR_FRAGMENTED_POOL)
        CAUSTICA_RESULT(VK_ERROR_UNKNOWN)
        CAUSTICA_RESULT(VK_ERROR_OUT_OF_POOL_MEMORY)
        CAUSTICA_RESULT(VK_ERROR_INVALID_EXTERNAL_HANDLE)
        CAUSTICA_RESULT(VK_ERROR_FRAGMENTATION)
        CAUSTICA_RESULT(VK_ERROR_INVALID_OPAQUE_CAPTURE_ADDRESS)
        CAUSTICA_RESULT(VK_PIPELINE_COMPILE_REQUIRED)
        CAUSTICA_RESULT(VK_ERROR_SURFACE_LOST_KHR)
        CAUSTICA_RESULT(VK_ERROR_NATIVE_WINDOW_IN_USE_KHR)
        CAUSTICA_RESULT(VK_SUBOPTIMAL_KHR)
        CAUSTICA_RESULT(VK_ERROR_OUT_OF_DATE_KHR)
        CAUSTICA_RESULT(VK_ERROR_INCOMPATIBLE_DISPLAY_KHR)
        CAUSTICA_RESULT(VK_ERROR_VALIDATION_FAILED_EXT)
        CAUSTICA_RESULT(VK_ERROR_INVALID_SHADER_NV)
        CAUSTICA_RESULT(VK_ERROR_NOT_PERMITTED_KHR)
        CAUSTICA_RESULT(VK_ERROR_FULL_SCREEN_EXCLUSIVE_MODE_LOST_EXT)
        CAUSTICA_RESULT(VK_THREAD_IDLE_KHR)
        CAUSTICA_RESULT(VK_THREAD_DONE_KHR)
        CAUSTICA_RESULT(VK_OPERATION_DEFERRED_KHR)
        CAUSTICA_RESULT(VK_OPERATION_NOT_DEFERRED_KHR)
#undef CAUSTICA_RESULT
        default:
            return fmt::format("VkResult({})", static_cast<int>(result));
    }
}

namespace {

std::string baseName(const std::string& path) {
    auto slash = path.find_last_of('/');
    return slash == std::string::npos ? path : path.substr(slash + 1);
}

std::string errorMessage(VkResult result, const std::string& expression, const std::string& file, int line,
                         const std::string& detail) {
    std::string message = fmt::format("{} failed with {} ({}:{})", expression, resultName(result),
                                      baseName(file), line);
    if (!detail.empty()) message += ": " + detail;
    else if (result == VK_ERROR_DEVICE_LOST)
        message += ": the device was lost (driver reset, GPU fault or watchdog); the render cannot continue";
    return message;
}

}  // namespace

VulkanError::VulkanError(VkResult result, std::string expression, std::string file, int line)
    : VulkanError(result, std::move(expression), std::move(file), line, std::string()) {}

VulkanError::VulkanError(VkResult result, std::string expression, std::string file, int line,
                         const std::string& detail)
    : std::runtime_error(errorMessage(result, expression, file, line, detail)),
      result_(result),
      expression_(std::move(expression)),
      file_(std::move(file)),
      line_(line) {}

// ---------------------------------------------------------------------------------------------
// Devices

const char* deviceTypeName(VkPhysicalDeviceType type) {
    switch (type) {
        case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete GPU";
        case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated GPU";
        case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual GPU";
        case VK_PHYSICAL_DEVICE_TYPE_CPU: return "CPU";
        default: return "other";
    }
}

std::string versionString(std::uint32_t v) {
    return fmt::format("Vulkan {}.{}.{}", VK_API_VERSION_MAJOR(v), VK_API_VERSION_MINOR(v), VK_API_VERSION_PATCH(v));
}

std::string describe(const DeviceInfo& d) {
    std::string s = fmt::format("[{}] {} ({}, {}, {}, {:.1f} GiB device-local)", d.index, d.name,
                                deviceTypeName(d.type), versionString(d.apiVersion), d.driver,
                                double(d.deviceLocalBytes) / double(1ull << 30));
    if (!d.suitable) s += " -- unsuitable: " + d.unsuitableBecause;
    return s;
}

namespace {

constexpr std::uint32_t kApiVersion = VK_API_VERSION_1_3;
constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

// Instance-level entry points fetched for one instance, so that listing devices never disturbs
// the globals volk loaded for the context's instance.
struct InstanceFns {
    PFN_vkEnumeratePhysicalDevices enumerate = nullptr;
    PFN_vkGetPhysicalDeviceProperties2 properties2 = nullptr;
    PFN_vkGetPhysicalDeviceFeatures2 features2 = nullptr;
    PFN_vkGetPhysicalDeviceQueueFamilyProperties queues = nullptr;
    PFN_vkGetPhysicalDeviceMemoryProperties memory = nullptr;

    explicit InstanceFns(VkInstance instance) {
        enumerate = reinterpret_cast<PFN_vkEnumeratePhysicalDevices>(
            vkGetInstanceProcAddr(instance, "vkEnumeratePhysicalDevices"));
        properties2 = reinterpret_cast<PFN_vkGetPhysicalDeviceProperties2>(
            vkGetInstanceProcAddr(instance, "vkGetPhysicalDeviceProperties2"));
        features2 = reinterpret_cast<PFN_vkGetPhysicalDeviceFeatures2>(
            vkGetInstanceProcAddr(instance, "vkGetPhysicalDeviceFeatures2"));
        queues = reinterpret_cast<PFN_vkGetPhysicalDeviceQueueFamilyProperties>(
            vkGetInstanceProcAddr(instance, "vkGetPhysicalDeviceQueueFamilyProperties"));
        memory = reinterpret_cast<PFN_vkGetPhysicalDeviceMemoryProperties>(
            vkGetInstanceProcAddr(instance, "vkGetPhysicalDeviceMemoryProperties"));
    }
};

struct Candidate {
    VkPhysicalDevice physical;
    DeviceInfo info;
};

std::vector<Candidate> enumerateDevices(VkInstance instance) {
    InstanceFns fns(instance);
    std::uint32_t count = 0;
    VK_CHECK(fns.enumerate(instance, &count, nullptr));
    std::vector<VkPhysicalDevice> physicals(count);
    VK_CHECK(fns.enumerate(instance, &count, physicals.data()));
    physicals.resize(count);

    std::vector<Candidate> out;
    for (std::uint32_t i = 0; i < count; ++i) {
        auto driver = make<VkPhysicalDeviceDriverProperties>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES);
        auto props = make<VkPhysicalDeviceProperties2>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &driver);
        fns.properties2(physicals[i], &props);

        Candidate c{physicals[i], {}};
        DeviceInfo& d = c.info;
        d.index = i;
        d.name = props.properties.deviceName;
        d.type = props.properties.deviceType;
        d.apiVersion = props.properties.apiVersion;
        d.driver = std::string(driver.driverName);
        if (driver.driverInfo[0]) d.driver += std::string(": ") + driver.driverInfo;

        VkPhysicalDeviceMemoryProperties mem{};
        fns.memory(physicals[i], &mem);
        for (std::uint32_t h = 0; h < mem.memoryHeapCount; ++h)
            if (mem.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) d.deviceLocalBytes += mem.memoryHeaps[h].size;

        std::vector<std::string> missing;
        if (d.apiVersion < kApiVersion) missing.push_back("Vulkan 1.3");
        std::uint32_t familyCount = 0;
        fns.queues(physicals[i], &familyCount, nullptr);
        std::vector<VkQueueFamilyProperties> families(familyCount);
        fns.queues(physicals[i], &familyCount, families.data());
        bool compute = std::any_of(families.begin(), families.end(),
                                   [](auto& f) { return (f.queueFlags & VK_QUEUE_COMPUTE_BIT) != 0; });
        if (!compute) missing.push_back("a compute queue");
        if (d.apiVersion >= kApiVersion) {
            auto f13 = make<VkPhysicalDeviceVulkan13Features>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES);
            auto f = make<VkPhysicalDeviceFeatures2>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, &f13);
            fns.features2(physicals[i], &f);
            if (!f13.maintenance4) missing.push_back("maintenance4");
            if (!f13.synchronization2) missing.push_back("synchronization2");
        }
        d.suitable = missing.empty();
        for (std::size_t k = 0; k < missing.size(); ++k) d.unsuitableBecause += (k ? ", " : "no ") + missing[k];
        out.push_back(std::move(c));
    }
    return out;
}

int typeRank(VkPhysicalDeviceType type) {
    switch (type) {
        case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 4;
        case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 3;
        case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
        case VK_PHYSICAL_DEVICE_TYPE_CPU: return 1;
        default: return 0;
    }
}

std::string lower(std::string s) {
    for (auto& ch : s) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    return s;
}

std::string deviceList(const std::vector<Candidate>& all) {
    if (all.empty()) return "no Vulkan devices were found (is a Vulkan driver installed?)";
    std::string s = "devices found:";
    for (auto& c : all) s += "\n  " + describe(c.info);
    return s;
}

const Candidate& chooseDevice(const std::vector<Candidate>& all, const std::string& request) {
    if (request.empty()) {
        std::vector<DeviceInfo> infos;
        for (auto& c : all) infos.push_back(c.info);
        const int best = preferredDevice(infos);
        if (best < 0) throw DeviceSelectionError("no Vulkan device is suitable; " + deviceList(all));
        return all[std::size_t(best)];
    }
    const Candidate* found = nullptr;
    bool digits = std::all_of(request.begin(), request.end(), [](char ch) { return std::isdigit((unsigned char)ch); });
    if (digits) {
        unsigned long index = std::stoul(request);
        for (auto& c : all)
            if (c.info.index == index) found = &c;
    } else {
        for (auto& c : all)
            if (lower(c.info.name).find(lower(request)) != std::string::npos && (!found || (c.info.suitable && !found->info.suitable)))
                found = &c;
    }
    if (!found) throw DeviceSelectionError(fmt::format("no Vulkan device matches '{}'; {}", request, deviceList(all)));
    if (!found->info.suitable)
        throw DeviceSelectionError(fmt::format("device '{}' cannot run caustica: {}; {}", found->info.name,
                                               found->info.unsuitableBecause, deviceList(all)));
    return *found;
}

void initVolk() {
    static const VkResult loaded = volkInitialize();
    if (loaded != VK_SUCCESS)
        throw VulkanError(loaded, "volkInitialize()", __FILE__, __LINE__,
                          "the Vulkan loader (libvulkan.so.1) was not found; install libvulkan1 and a driver");
}

bool hasExtension(const std::vector<VkExtensionProperties>& list, const char* name) {
    return std::any_of(list.begin(), list.end(), [&](auto& e) { return std::strcmp(e.extensionName, name) == 0; });
}

std::vector<VkExtensionProperties> instanceExtensions(const char* layer) {
    std::uint32_t n = 0;
    VK_CHECK(vkEnumerateInstanceExtensionProperties(layer, &n, nullptr));
    std::vector<VkExtensionProperties> list(n);
    VK_CHECK(vkEnumerateInstanceExtensionProperties(layer, &n, list.data()));
    list.resize(n);
    return list;
}

bool envFlag(const char* name) {
    const char* v = std::getenv(name);
    return v && *v && std::strcmp(v, "0") != 0 && lower(v) != "false" && lower(v) != "off";
}

VKAPI_ATTR VkBool32 VKAPI_CALL messengerCallback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                 VkDebugUtilsMessageTypeFlagsEXT,
                                                 const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
    auto* context = static_cast<Context*>(user);
    ValidationMessage m{severity, data->pMessageIdName ? data->pMessageIdName : "",
                        data->pMessage ? data->pMessage : ""};
    context->recordMessage(std::move(m));
    return VK_FALSE;  // never abort the call
}

VkDebugUtilsMessengerCreateInfoEXT messengerInfo(Context* context) {
    auto info = make<VkDebugUtilsMessengerCreateInfoEXT>(VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT);
    info.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    info.pfnUserCallback = messengerCallback;
    info.pUserData = context;
    return info;
}

// Without relying on volk's globals, which may belong to another instance or none yet.
void destroyInstance(VkInstance instance) {
    auto destroy = reinterpret_cast<PFN_vkDestroyInstance>(vkGetInstanceProcAddr(instance, "vkDestroyInstance"));
    if (destroy) destroy(instance, nullptr);
}

// A bare instance for listing devices.
struct BareInstance {
    VkInstance instance = VK_NULL_HANDLE;
    BareInstance() {
        initVolk();
        auto app = make<VkApplicationInfo>(VK_STRUCTURE_TYPE_APPLICATION_INFO);
        app.pApplicationName = "caustica";
        app.apiVersion = kApiVersion;
        auto info = make<VkInstanceCreateInfo>(VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO);
        info.pApplicationInfo = &app;
        const char* portability = VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME;
        if (hasExtension(instanceExtensions(nullptr), portability)) {
            info.enabledExtensionCount = 1;
            info.ppEnabledExtensionNames = &portability;
            info.flags |= VK_INSTANCE_CREATE_ENUMERATE_PORTABILITY_BIT_KHR;
        }
        VK_CHECK(vkCreateInstance(&info, nullptr, &instance));
    }
    ~BareInstance() { destroyInstance(instance); }
};

}  // namespace

int preferredDevice(const std::vector<DeviceInfo>& devices) {
    int best = -1;
    for (std::size_t i = 0; i < devices.size(); ++i)
        if (devices[i].suitable && (best < 0 || typeRank(devices[i].type) > typeRank(devices[std::size_t(best)].type)))
            best = int(i);
    return best;
}

std::vector<DeviceInfo> listDevices() {
    BareInstance bare;
    std::vector<DeviceInfo> out;
    for (auto& c : enumerateDevices(bare.instance)) out.push_back(c.info);
    return out;
}

// ---------------------------------------------------------------------------------------------
// Context

Context::Context(const ContextOptions& options) {
    initVolk();
    validation_ = options.validate || envFlag("CAUSTICA_VALIDATE");
    createInstance(options);
    try {
        choosePhysicalDevice(options);
        chooseQueueFamily(options);
        createDevice(options);
        allocator_ = makeDedicatedAllocator(*this);
    } catch (...) {
        allocator_.reset();
        if (device_) vkDestroyDevice(device_, nullptr);
        messenger_.reset();
        destroyInstance(instance_);
        throw;
    }
}

// The instance with the validation layer (and synchronization validation) where asked for, debug
// utils where offered, and the caller's extensions.
void Context::createInstance(const ContextOptions& options) {
    std::vector<const char*> layers, extensions;
    auto available = instanceExtensions(nullptr);
    if (validation_) {
        std::uint32_t n = 0;
        VK_CHECK(vkEnumerateInstanceLayerProperties(&n, nullptr));
        std::vector<VkLayerProperties> all(n);
        VK_CHECK(vkEnumerateInstanceLayerProperties(&n, all.data()));
        bool found = std::any_of(all.begin(), all.begin() + n,
                                 [](auto& l) { return std::strcmp(l.layerName, kValidationLayer) == 0; });
        if (!found)
            throw VulkanError(VK_ERROR_LAYER_NOT_PRESENT, "vkCreateInstance", __FILE__, __LINE__,
                              "validation was requested (--validate or CAUSTICA_VALIDATE=1) but "
                              "VK_LAYER_KHRONOS_validation is not installed (package vulkan-validationlayers)");
        layers.push_back(kValidationLayer);
        auto layerExtensions = instanceExtensions(kValidationLayer);
        available.insert(available.end(), layerExtensions.begin(), layerExtensions.end());
        syncValidation_ = hasExtension(available, VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
        if (syncValidation_) extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
    }
    debugUtils_ = hasExtension(available, VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    if (debugUtils_) extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    debugLabels_ = debugUtils_ && (validation_ || envFlag("CAUSTICA_DEBUG_LABELS"));
    for (const std::string& name : options.instanceExtensions) {
        if (!hasExtension(available, name.c_str()))
            throw VulkanError(VK_ERROR_EXTENSION_NOT_PRESENT, "vkCreateInstance", __FILE__, __LINE__,
                              "the instance extension " + name + " is not available");
        if (std::none_of(extensions.begin(), extensions.end(), [&](const char* e) { return name == e; }))
            extensions.push_back(name.c_str());
    }
    VkInstanceCreateFlags flags = 0;
    if (hasExtension(available, VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME)) {
        extensions.push_back(VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME);
        flags |= VK_INSTANCE_CREATE_ENUMERATE_PORTABILITY_BIT_KHR;
    }

    auto app = make<VkApplicationInfo>(VK_STRUCTURE_TYPE_APPLICATION_INFO);
    app.pApplicationName = options.applicationName.c_str();
    app.pEngineName = "caustica";
    app.engineVersion = VK_MAKE_API_VERSION(0, 0, 1, 0);
    app.apiVersion = kApiVersion;

    auto instanceInfo = make<VkInstanceCreateInfo>(VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO);
    instanceInfo.flags = flags;
    instanceInfo.pApplicationInfo = &app;
    instanceInfo.enabledLayerCount = std::uint32_t(layers.size());
    instanceInfo.ppEnabledLayerNames = layers.data();
    instanceInfo.enabledExtensionCount = std::uint32_t(extensions.size());
    instanceInfo.ppEnabledExtensionNames = extensions.data();

    // Chained so that messages of vkCreateInstance/vkDestroyInstance are recorded too.
    VkDebugUtilsMessengerCreateInfoEXT messenger = messengerInfo(this);
    const VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
    auto features = make<VkValidationFeaturesEXT>(VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT);
    features.enabledValidationFeatureCount = 1;
    features.pEnabledValidationFeatures = enables;
    const void* chain = nullptr;
    if (validation_ && debugUtils_) {
        messenger.pNext = chain;
        chain = &messenger;
    }
    if (syncValidation_) {
        features.pNext = chain;
        chain = &features;
    }
    instanceInfo.pNext = chain;
    VK_CHECK(vkCreateInstance(&instanceInfo, nullptr, &instance_));
}

void Context::choosePhysicalDevice(const ContextOptions& options) {
    // Physical device: chosen through entry points fetched for this instance alone, so that
    // a failed choice leaves the globals volk loaded for another context untouched.
    auto candidates = enumerateDevices(instance_);
    const Candidate& chosen = chooseDevice(candidates, options.device);
    physical_ = chosen.physical;
    info_ = chosen.info;

    // Device-level functions go through the loader's dispatch (volkLoadInstance rather than
    // volkLoadDevice), which stays correct with several contexts in one process.
    volkLoadInstance(instance_);
    if (validation_ && debugUtils_) {
        VkDebugUtilsMessengerCreateInfoEXT info = messengerInfo(this);
        VkDebugUtilsMessengerEXT handle = VK_NULL_HANDLE;
        VK_CHECK(vkCreateDebugUtilsMessengerEXT(instance_, &info, nullptr, &handle));
        messenger_ = UniqueMessenger(instance_, handle);
    }

    auto m3 = make<VkPhysicalDeviceMaintenance3Properties>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES);
    auto props2 = make<VkPhysicalDeviceProperties2>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &m3);
    vkGetPhysicalDeviceProperties2(physical_, &props2);
    properties_ = props2.properties;
    maxAllocation_ = m3.maxMemoryAllocationSize;
    vkGetPhysicalDeviceMemoryProperties(physical_, &memory_);
}

// A compute queue family the caller accepts, one with timestamps where there is a choice.
void Context::chooseQueueFamily(const ContextOptions& options) {
    std::uint32_t familyCount = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(physical_, &familyCount, nullptr);
    std::vector<VkQueueFamilyProperties> families(familyCount);
    vkGetPhysicalDeviceQueueFamilyProperties(physical_, &familyCount, families.data());
    int pick = -1;
    for (std::uint32_t f = 0; f < familyCount; ++f) {
        if (!(families[f].queueFlags & VK_QUEUE_COMPUTE_BIT)) continue;
        if (options.acceptQueueFamily && !options.acceptQueueFamily(instance_, physical_, f, families[f])) continue;
        if (pick < 0 || (families[f].timestampValidBits > 0 && families[pick].timestampValidBits == 0)) pick = int(f);
    }
    if (pick < 0)
        throw DeviceSelectionError(fmt::format("device '{}' has no queue family that is suitable here", info_.name));
    queueFamily_ = std::uint32_t(pick);
    timestampValidBits_ = families[queueFamily_].timestampValidBits;
    if (properties_.limits.timestampPeriod <= 0.0f) timestampValidBits_ = 0;
}

// The logical device: the memory budget, float atomic adds (the forward light transport),
// synchronization2 and maintenance4, and the caller's extensions.
void Context::createDevice(const ContextOptions& options) {
    std::uint32_t n = 0;
    VK_CHECK(vkEnumerateDeviceExtensionProperties(physical_, nullptr, &n, nullptr));
    std::vector<VkExtensionProperties> deviceExtensions(n);
    VK_CHECK(vkEnumerateDeviceExtensionProperties(physical_, nullptr, &n, deviceExtensions.data()));
    deviceExtensions.resize(n);
    std::vector<const char*> enabled;
    memoryBudget_ = hasExtension(deviceExtensions, VK_EXT_MEMORY_BUDGET_EXTENSION_NAME);
    if (memoryBudget_) enabled.push_back(VK_EXT_MEMORY_BUDGET_EXTENSION_NAME);
    for (const std::string& name : options.deviceExtensions) {
        if (!hasExtension(deviceExtensions, name.c_str()))
            throw VulkanError(VK_ERROR_EXTENSION_NOT_PRESENT, "vkCreateDevice", __FILE__, __LINE__,
                              "the device extension " + name + " is not available on " + info_.name);
        enabled.push_back(name.c_str());
    }
    // Required wherever it is offered (MoltenVK and other layered drivers).
    if (hasExtension(deviceExtensions, "VK_KHR_portability_subset")) enabled.push_back("VK_KHR_portability_subset");

    // Float atomic adds on storage buffers carry the forward (splat) light transport.
    const bool atomicFloatExtension = hasExtension(deviceExtensions, VK_EXT_SHADER_ATOMIC_FLOAT_EXTENSION_NAME);
    auto supportedAtomics =
        make<VkPhysicalDeviceShaderAtomicFloatFeaturesEXT>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_FLOAT_FEATURES_EXT);
    auto supported13 = make<VkPhysicalDeviceVulkan13Features>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES,
                                                              atomicFloatExtension ? &supportedAtomics : nullptr);
    auto supported = make<VkPhysicalDeviceFeatures2>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, &supported13);
    vkGetPhysicalDeviceFeatures2(physical_, &supported);
    atomicFloatAdd_ = atomicFloatExtension && supportedAtomics.shaderBufferFloat32AtomicAdd;
    auto wantAtomics =
        make<VkPhysicalDeviceShaderAtomicFloatFeaturesEXT>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_FLOAT_FEATURES_EXT);
    wantAtomics.shaderBufferFloat32AtomicAdd = VK_TRUE;
    if (atomicFloatAdd_) enabled.push_back(VK_EXT_SHADER_ATOMIC_FLOAT_EXTENSION_NAME);

    auto want13 = make<VkPhysicalDeviceVulkan13Features>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES,
                                                         atomicFloatAdd_ ? &wantAtomics : nullptr);
    want13.maintenance4 = VK_TRUE;      // LocalSizeId, which glslang emits for vulkan1.3
    want13.synchronization2 = VK_TRUE;  // vkCmdPipelineBarrier2, vkQueueSubmit2
    auto want = make<VkPhysicalDeviceFeatures2>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, &want13);
    // Lets shaders read storage images declared without a format qualifier, where available.
    want.features.shaderStorageImageReadWithoutFormat = supported.features.shaderStorageImageReadWithoutFormat;
    want.features.shaderStorageImageWriteWithoutFormat = supported.features.shaderStorageImageWriteWithoutFormat;

    const float priority = 1.0f;
    auto queueInfo = make<VkDeviceQueueCreateInfo>(VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO);
    queueInfo.queueFamilyIndex = queueFamily_;
    queueInfo.queueCount = 1;
    queueInfo.pQueuePriorities = &priority;

    auto deviceInfo = make<VkDeviceCreateInfo>(VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO, &want);
    deviceInfo.queueCreateInfoCount = 1;
    deviceInfo.pQueueCreateInfos = &queueInfo;
    deviceInfo.enabledExtensionCount = std::uint32_t(enabled.size());
    deviceInfo.ppEnabledExtensionNames = enabled.data();
    VK_CHECK(vkCreateDevice(physical_, &deviceInfo, nullptr, &device_));
    vkGetDeviceQueue(device_, queueFamily_, 0, &queue_);
    name(device_, VK_OBJECT_TYPE_DEVICE, "caustica device");
    name(queue_, VK_OBJECT_TYPE_QUEUE, "caustica compute queue");
}

Context::~Context() {
    if (device_) vkDeviceWaitIdle(device_);
    allocator_.reset();
    if (device_) vkDestroyDevice(device_, nullptr);
    messenger_.reset();
    if (instance_) destroyInstance(instance_);
}

VkDeviceSize Context::heapBudget(std::uint32_t heap) const {
    if (heap >= memory_.memoryHeapCount) return 0;
    if (!memoryBudget_) return memory_.memoryHeaps[heap].size;
    auto budget = make<VkPhysicalDeviceMemoryBudgetPropertiesEXT>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MEMORY_BUDGET_PROPERTIES_EXT);
    auto props = make<VkPhysicalDeviceMemoryProperties2>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MEMORY_PROPERTIES_2, &budget);
    vkGetPhysicalDeviceMemoryProperties2(physical_, &props);
    VkDeviceSize free = budget.heapBudget[heap] > budget.heapUsage[heap] ? budget.heapBudget[heap] - budget.heapUsage[heap] : 0;
    return free;
}

std::vector<ValidationMessage> Context::validationMessages() const {
    std::lock_guard lock(messagesMutex_);
    return messages_;
}

std::size_t Context::validationMessageCount() const {
    std::lock_guard lock(messagesMutex_);
    return messages_.size();
}

void Context::clearValidationMessages() {
    std::lock_guard lock(messagesMutex_);
    messages_.clear();
}

void Context::recordMessage(ValidationMessage message) {
    std::lock_guard lock(messagesMutex_);
    messages_.push_back(std::move(message));
}

void Context::setName(VkObjectType type, std::uint64_t handle, const std::string& objectName) const {
    if (!debugUtils_ || !vkSetDebugUtilsObjectNameEXT || !device_ || !handle) return;
    auto info = make<VkDebugUtilsObjectNameInfoEXT>(VK_STRUCTURE_TYPE_DEBUG_UTILS_OBJECT_NAME_INFO_EXT);
    info.objectType = type;
    info.objectHandle = handle;
    info.pObjectName = objectName.c_str();
    VK_CHECK(vkSetDebugUtilsObjectNameEXT(device_, &info));
}

void Context::submitAndWait(VkCommandBuffer commands, VkFence fence, std::chrono::milliseconds timeout) const {
    VK_CHECK(vkResetFences(device_, 1, &fence));
    auto cb = make<VkCommandBufferSubmitInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_SUBMIT_INFO);
    cb.commandBuffer = commands;
    auto submit = make<VkSubmitInfo2>(VK_STRUCTURE_TYPE_SUBMIT_INFO_2);
    submit.commandBufferInfoCount = 1;
    submit.pCommandBufferInfos = &cb;
    VK_CHECK(vkQueueSubmit2(queue_, 1, &submit, fence));
    // A CPU driver has no watchdog, and on a loaded machine its first submission also compiles
    // the shaders (lavapipe compiles on first use): it gets far longer before a hang is declared.
    if (timeout == kDefaultTimeout && info_.type == VK_PHYSICAL_DEVICE_TYPE_CPU) timeout = kCpuTimeout;
    const auto ns = std::uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(timeout).count());
    VkResult r = vkWaitForFences(device_, 1, &fence, VK_TRUE, ns);
    if (r == VK_TIMEOUT)
        throw VulkanError(r, "vkWaitForFences(submission)", __FILE__, __LINE__,
                          fmt::format("the GPU did not finish one submission within {} s; the device may be hung",
                                      double(timeout.count()) / 1000.0));
    if (r != VK_SUCCESS) throw VulkanError(r, "vkWaitForFences(submission)", __FILE__, __LINE__);
}

}  // namespace caustica::vk
