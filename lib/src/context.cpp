#include "bnr/context.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <mutex>
#include <vector>

#include "bnr/error.hpp"
#include "device_functions.hpp"

namespace bnr {

struct Context::State {
    bool owns = false;
    VkInstance instance = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    std::uint32_t queue_family = 0;
    VkQueue queue = VK_NULL_HANDLE;
    std::string name;
    DeviceFunctions fn;
    PFN_vkDestroyInstance destroy_instance = nullptr;
    PFN_vkDestroyDevice destroy_device = nullptr;
    PFN_vkDestroyDebugUtilsMessengerEXT destroy_messenger = nullptr;
    std::function<void(const std::string&)> on_message;
    std::atomic<std::size_t> messages{0};
    std::mutex queue_mutex;  // Context::submit
    struct Leftover {
        VkFence fence;
        std::chrono::nanoseconds timeout;
        std::function<void(const Context&)> release;
    };
    std::mutex leftovers_mutex;
    std::vector<Leftover> leftovers;  // Context::release_after
};

namespace {

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return s;
}

VKAPI_ATTR VkBool32 VKAPI_CALL on_debug_message(VkDebugUtilsMessageSeverityFlagBitsEXT,
                                                VkDebugUtilsMessageTypeFlagsEXT,
                                                const VkDebugUtilsMessengerCallbackDataEXT* data,
                                                void* user) {
    auto* state = static_cast<Context::State*>(user);
    state->messages.fetch_add(1);
    std::string text = data && data->pMessage ? data->pMessage : "(no message)";
    if (state->on_message) state->on_message(text);
    else std::cerr << "bnr: Vulkan validation: " << text << "\n";
    return VK_FALSE;
}

template <typename T>
T load_global(PFN_vkGetInstanceProcAddr gipa, VkInstance instance, const char* name) {
    auto fn = reinterpret_cast<T>(gipa(instance, name));
    if (!fn) throw Error(ErrorCode::VulkanError, std::string("cannot load Vulkan function ") + name);
    return fn;
}

int device_rank(VkPhysicalDeviceType type) {
    switch (type) {
        case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 0;
        case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 1;
        case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
        case VK_PHYSICAL_DEVICE_TYPE_CPU: return 3;
        default: return 4;
    }
}

}  // namespace

Context::Context(std::unique_ptr<State> state) : state_(std::move(state)) {}

Context::~Context() {
    if (!state_) return;
    // What Reconstructors left running: each waited for at most its own timeout, from one deadline
    // (so a hung device costs the longest timeout once, not one per leftover).
    bool unfinished = false;
    std::chrono::nanoseconds longest{0};
    for (const State::Leftover& l : state_->leftovers) longest = std::max(longest, l.timeout);
    const auto deadline = std::chrono::steady_clock::now() + longest;
    for (State::Leftover& l : state_->leftovers) {
        const auto left = std::max(std::chrono::nanoseconds{0},
                                   std::min(l.timeout, std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                           deadline - std::chrono::steady_clock::now())));
        const VkResult r = state_->fn.vkWaitForFences(state_->device, 1, &l.fence, VK_TRUE,
                                                      static_cast<std::uint64_t>(left.count()));
        // A lost device's objects may be destroyed; a device still running them may not.
        if (r == VK_SUCCESS || r == VK_ERROR_DEVICE_LOST) l.release(*this);
        else unfinished = true;
    }
    state_->leftovers.clear();
    if (!state_->owns) return;
    if (unfinished) return;  // vkDeviceWaitIdle would wait for ever; the process's exit frees the device
    if (state_->device) {
        state_->fn.vkDeviceWaitIdle(state_->device);
        state_->destroy_device(state_->device, nullptr);
    }
    if (state_->messenger) state_->destroy_messenger(state_->instance, state_->messenger, nullptr);
    if (state_->instance) state_->destroy_instance(state_->instance, nullptr);
}

std::shared_ptr<Context> Context::create(const ContextOptions& options) {
    auto state = std::make_unique<State>();
    state->owns = true;
    state->on_message = options.on_validation_message;
    PFN_vkGetInstanceProcAddr gipa = vkGetInstanceProcAddr;  // the one loader entry point bnr uses

    auto create_instance = load_global<PFN_vkCreateInstance>(gipa, VK_NULL_HANDLE, "vkCreateInstance");
    auto enum_layers = load_global<PFN_vkEnumerateInstanceLayerProperties>(gipa, VK_NULL_HANDLE, "vkEnumerateInstanceLayerProperties");

    std::vector<const char*> layers;
    std::vector<const char*> extensions;
    VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
    VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
    VkDebugUtilsMessengerCreateInfoEXT messenger_info{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    messenger_info.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    messenger_info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                                 VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    messenger_info.pfnUserCallback = on_debug_message;
    messenger_info.pUserData = state.get();
    if (options.validation) {
        std::uint32_t count = 0;
        enum_layers(&count, nullptr);
        std::vector<VkLayerProperties> props(count);
        enum_layers(&count, props.data());
        bool found = std::any_of(props.begin(), props.end(), [](const VkLayerProperties& p) {
            return std::strcmp(p.layerName, "VK_LAYER_KHRONOS_validation") == 0;
        });
        if (!found)
            throw Error(ErrorCode::Unsupported,
                        "validation was requested but VK_LAYER_KHRONOS_validation is not installed "
                        "(Debian: apt-get install vulkan-validationlayers)");
        layers.push_back("VK_LAYER_KHRONOS_validation");
        extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
        extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
        features.enabledValidationFeatureCount = 1;
        features.pEnabledValidationFeatures = enables;
        features.pNext = &messenger_info;
    }

    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.pApplicationName = "bnr";
    app.pEngineName = "bnr";
    app.apiVersion = VK_API_VERSION_1_1;
    VkInstanceCreateInfo ici{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    ici.pNext = options.validation ? &features : nullptr;
    ici.pApplicationInfo = &app;
    ici.enabledLayerCount = static_cast<std::uint32_t>(layers.size());
    ici.ppEnabledLayerNames = layers.data();
    ici.enabledExtensionCount = static_cast<std::uint32_t>(extensions.size());
    ici.ppEnabledExtensionNames = extensions.data();
    VkResult r = create_instance(&ici, nullptr, &state->instance);
    if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED)
        throw Error(ErrorCode::DeviceNotFound,
                    std::string("no Vulkan driver could be loaded (") + vk_result_name(r) +
                        "); on a machine without a GPU install Mesa's lavapipe (Debian: mesa-vulkan-drivers)");
    check_vk(r, "vkCreateInstance");
    VkInstance instance = state->instance;
    state->destroy_instance = load_global<PFN_vkDestroyInstance>(gipa, instance, "vkDestroyInstance");

    if (options.validation) {
        auto create_messenger = load_global<PFN_vkCreateDebugUtilsMessengerEXT>(gipa, instance, "vkCreateDebugUtilsMessengerEXT");
        state->destroy_messenger = load_global<PFN_vkDestroyDebugUtilsMessengerEXT>(gipa, instance, "vkDestroyDebugUtilsMessengerEXT");
        check_vk(create_messenger(instance, &messenger_info, nullptr, &state->messenger), "vkCreateDebugUtilsMessengerEXT");
    }

    auto enum_devices = load_global<PFN_vkEnumeratePhysicalDevices>(gipa, instance, "vkEnumeratePhysicalDevices");
    auto get_props = load_global<PFN_vkGetPhysicalDeviceProperties>(gipa, instance, "vkGetPhysicalDeviceProperties");
    auto get_queues = load_global<PFN_vkGetPhysicalDeviceQueueFamilyProperties>(gipa, instance, "vkGetPhysicalDeviceQueueFamilyProperties");
    std::uint32_t count = 0;
    check_vk(enum_devices(instance, &count, nullptr), "vkEnumeratePhysicalDevices");
    std::vector<VkPhysicalDevice> devices(count);
    check_vk(enum_devices(instance, &count, devices.data()), "vkEnumeratePhysicalDevices");
    if (devices.empty())
        throw Error(ErrorCode::DeviceNotFound,
                    "no Vulkan device found; on a machine without a GPU install Mesa's lavapipe (Debian: mesa-vulkan-drivers)");

    std::string wanted = options.device;
    if (wanted.empty()) {
        if (const char* env = std::getenv("BNR_DEVICE")) wanted = env;
    }
    std::string available;
    int best_rank = 1 << 30;
    for (VkPhysicalDevice d : devices) {
        VkPhysicalDeviceProperties p;
        get_props(d, &p);
        available += std::string(available.empty() ? "" : ", ") + "'" + p.deviceName + "'";
        std::uint32_t nq = 0;
        get_queues(d, &nq, nullptr);
        std::vector<VkQueueFamilyProperties> qf(nq);
        get_queues(d, &nq, qf.data());
        int family = -1;
        for (std::uint32_t i = 0; i < nq; ++i)
            if (qf[i].queueFlags & VK_QUEUE_COMPUTE_BIT) { family = static_cast<int>(i); break; }
        if (family < 0) continue;
        int rank = device_rank(p.deviceType);
        if (!wanted.empty()) {
            if (lower(p.deviceName).find(lower(wanted)) == std::string::npos) continue;
            rank = 0;
        }
        if (rank < best_rank) {
            best_rank = rank;
            state->physical = d;
            state->queue_family = static_cast<std::uint32_t>(family);
            state->name = p.deviceName;
        }
    }
    if (!state->physical)
        throw Error(ErrorCode::DeviceNotFound,
                    (wanted.empty() ? std::string("no Vulkan device with a compute queue")
                                    : "no Vulkan device matches '" + wanted + "'") +
                        "; available: " + available);

    auto create_device = load_global<PFN_vkCreateDevice>(gipa, instance, "vkCreateDevice");
    auto get_dpa = load_global<PFN_vkGetDeviceProcAddr>(gipa, instance, "vkGetDeviceProcAddr");
    float priority = 1.0f;
    VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    qci.queueFamilyIndex = state->queue_family;
    qci.queueCount = 1;
    qci.pQueuePriorities = &priority;
    VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
    dci.queueCreateInfoCount = 1;
    dci.pQueueCreateInfos = &qci;
    check_vk(create_device(state->physical, &dci, nullptr, &state->device), "vkCreateDevice");
    state->destroy_device = reinterpret_cast<PFN_vkDestroyDevice>(get_dpa(state->device, "vkDestroyDevice"));
    state->fn.load(instance, gipa, state->device, get_dpa);
    state->fn.vkGetDeviceQueue(state->device, state->queue_family, 0, &state->queue);
    return std::make_shared<Context>(std::move(state));
}

std::shared_ptr<Context> Context::borrow(const ExternalDevice& ext) {
    if (!ext.instance || !ext.physical_device || !ext.device)
        throw Error(ErrorCode::InvalidArgument, "ExternalDevice: instance, physical_device and device must all be set");
    if (!ext.get_instance_proc_addr || !ext.get_device_proc_addr)
        throw Error(ErrorCode::InvalidArgument, "ExternalDevice: get_instance_proc_addr and get_device_proc_addr must be set");
    auto state = std::make_unique<State>();
    state->owns = false;
    state->instance = ext.instance;
    state->physical = ext.physical_device;
    state->device = ext.device;
    state->queue_family = ext.queue_family;
    state->queue = ext.queue;
    state->fn.load(ext.instance, ext.get_instance_proc_addr, ext.device, ext.get_device_proc_addr);
    std::uint32_t nq = 0;
    state->fn.vkGetPhysicalDeviceQueueFamilyProperties(ext.physical_device, &nq, nullptr);
    std::vector<VkQueueFamilyProperties> qf(nq);
    state->fn.vkGetPhysicalDeviceQueueFamilyProperties(ext.physical_device, &nq, qf.data());
    if (ext.queue_family >= nq || !(qf[ext.queue_family].queueFlags & VK_QUEUE_COMPUTE_BIT))
        throw Error(ErrorCode::InvalidArgument,
                    "ExternalDevice: queue family " + std::to_string(ext.queue_family) + " does not support compute");
    VkPhysicalDeviceProperties p;
    state->fn.vkGetPhysicalDeviceProperties(ext.physical_device, &p);
    state->name = p.deviceName;
    return std::make_shared<Context>(std::move(state));
}

const std::string& Context::device_name() const { return state_->name; }
bool Context::owns_device() const { return state_->owns; }
VkDevice Context::device() const { return state_->device; }
VkPhysicalDevice Context::physical_device() const { return state_->physical; }
std::uint32_t Context::queue_family() const { return state_->queue_family; }
VkQueue Context::queue() const { return state_->queue; }

VkResult Context::submit(const VkSubmitInfo& info, VkFence fence) const {
    std::lock_guard<std::mutex> lock(state_->queue_mutex);
    return state_->fn.vkQueueSubmit(state_->queue, 1, &info, fence);
}
const DeviceFunctions& Context::functions() const { return state_->fn; }

void Context::release_after(VkFence fence, std::chrono::nanoseconds timeout,
                            std::function<void(const Context&)> release) const {
    std::lock_guard<std::mutex> lock(state_->leftovers_mutex);
    state_->leftovers.push_back({fence, timeout, std::move(release)});
}

void Context::release_finished() const {
    std::vector<State::Leftover> done;
    {
        std::lock_guard<std::mutex> lock(state_->leftovers_mutex);
        auto& all = state_->leftovers;
        for (auto it = all.begin(); it != all.end();) {
            const VkResult r = state_->fn.vkWaitForFences(state_->device, 1, &it->fence, VK_TRUE, 0);
            if (r == VK_SUCCESS || r == VK_ERROR_DEVICE_LOST) {
                done.push_back(std::move(*it));
                it = all.erase(it);
            } else {
                ++it;
            }
        }
    }
    for (State::Leftover& l : done) l.release(*this);
}
std::size_t Context::validation_message_count() const { return state_->messages.load(); }

}  // namespace bnr
