// bnr_pathtracer: a small progressive GPU path tracer, the integration example for renderer authors.
//
// The renderer owns its Vulkan instance, device and command buffers. Every frame it records, into
// ONE command buffer: its trace pass (1 sample per pixel, accumulated on the GPU into M1, M2 and the
// first-hit G-buffer as running means) and then bnr's reconstruction of the frame so far
// (Reconstructor::record). Frames are submitted back to back with no CPU read-back in between; the
// images are read back once, at the end, and written as the generic-layout EXRs bnr's CLI reads.
//
//   bnr_pathtracer --scene cornell|fog|caustics --size 256 --spp 64 --out DIR
//                  [--sampler white|bnds] [--seed S] [--max-depth 6] [--bnr-every K] [--frames-per-submit F]
//                  [--nee on|off] [--validation] [--quiet]
//   bnr_pathtracer compare [--scene cornell] [--size 128] [--spp 4,16] [--ref-spp 1024] [--out bnr-compare]
//                  [--cache DIR]   (MC | BNDS | MC + bnr against a cached reference; see README.md)
//
// Output in DIR: frame.exr (R,G,B, m2.R,m2.G,m2.B), gbuffer.exr (normal.X/Y/Z, depth, albedo.R/G/B,
// position.X/Y/Z, emission.R/G/B, object_id), bnr.exr (R,G,B), mc.png and bnr.png (previews).
// It prints one line "stats: ..." with the frame time and summary values that the tests parse.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <vulkan/vulkan.h>

#include "bnr/analysis/metrics.hpp"
#include "bnr/bnr.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/io/png.hpp"
#include "spirv/pt_trace.h"

namespace {

void check(VkResult r, const char* what) {
    if (r != VK_SUCCESS) throw std::runtime_error(std::string(what) + " failed (VkResult " + std::to_string(r) + ")");
}

// ---------------------------------------------------------------- scenes
struct Object {
    float a[4];
    float b[4];
    float albedo[4];    // w: material 0 diffuse, 1 dielectric, 2 checkered
    float emission[4];  // w: shape 0 sphere, 1 box
};

Object box(float x0, float y0, float z0, float x1, float y1, float z1, float r, float g, float b, float material = 0,
           float er = 0, float eg = 0, float eb = 0) {
    return Object{{x0, y0, z0, 0}, {x1, y1, z1, 1.5f}, {r, g, b, material}, {er, eg, eb, 1}};
}
Object sphere(float x, float y, float z, float radius, float r, float g, float b, float material, float ior = 1.5f) {
    return Object{{x, y, z, radius}, {0, 0, 0, ior}, {r, g, b, material}, {0, 0, 0, 0}};
}

// The Cornell room: [-1, 1]^3, open towards +z where the camera is.
std::vector<Object> cornell_room(bool with_boxes) {
    const float t = 0.05f;  // wall thickness (outside the room)
    std::vector<Object> o;
    o.push_back(box(-1 - t, -1, -1, -1, 1, 1, 0.63f, 0.065f, 0.05f));   // left: red
    o.push_back(box(1, -1, -1, 1 + t, 1, 1, 0.14f, 0.45f, 0.091f));     // right: green
    o.push_back(box(-1 - t, -1 - t, -1, 1 + t, -1, 1, 0.73f, 0.73f, 0.73f));  // floor
    o.push_back(box(-1 - t, 1, -1, 1 + t, 1 + t, 1, 0.73f, 0.73f, 0.73f));    // ceiling
    o.push_back(box(-1 - t, -1 - t, -1 - t, 1 + t, 1 + t, -1, 0.73f, 0.73f, 0.73f));  // back
    // the area light: a thin panel slightly below the ceiling, visible to the camera
    o.push_back(box(-0.3f, 0.94f, -0.3f, 0.3f, 0.95f, 0.3f, 0.78f, 0.78f, 0.78f, 0, 17.0f, 12.0f, 4.0f));
    if (with_boxes) {
        o.push_back(box(-0.65f, -1, -0.7f, -0.05f, 0.2f, -0.1f, 0.73f, 0.73f, 0.73f));  // tall box
        o.push_back(box(0.1f, -1, -0.1f, 0.7f, -0.4f, 0.5f, 0.73f, 0.73f, 0.73f));     // short box
    }
    return o;
}

std::vector<Object> make_scene(const std::string& name) {
    if (name == "cornell" || name == "fog") return cornell_room(true);
    if (name == "caustics") {
        std::vector<Object> o;
        o.push_back(box(-4, -1.05f, -4, 4, -1, 4, 0.8f, 0.8f, 0.8f, 2));                  // checkered floor
        o.push_back(box(-4, -1.05f, -2.05f, 4, 4, -2, 0.5f, 0.5f, 0.55f));                // back wall
        o.push_back(sphere(0.0f, -0.4f, -0.2f, 0.6f, 1, 1, 1, 1, 1.5f));                  // glass sphere
        o.push_back(box(0.5f, 1.6f, -0.2f, 0.9f, 1.62f, 0.2f, 0.8f, 0.8f, 0.8f, 0, 60, 56, 50));  // small light
        return o;
    }
    throw std::runtime_error("unknown scene '" + name + "' (cornell, fog, caustics)");
}

// ---------------------------------------------------------------- Vulkan helpers
struct PushConstants {
    std::int32_t width, height, frame;
    std::uint32_t seed;
    std::int32_t sampler_kind, max_depth, object_count, use_medium;
    float sigma_t, medium_albedo;
    std::int32_t mask_width, mask_height, mask_channels;
    float tan_half_fov, cam_z, environment;
    std::int32_t use_nee, pad1, pad2, pad3;
    float medium_min[4];
    float medium_max[4];
};
static_assert(sizeof(PushConstants) == 112, "push constant layout");

struct Image {
    VkImage image = VK_NULL_HANDLE;
    VkImageView view = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
};
struct Buffer {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    void* mapped = nullptr;
    VkDeviceSize size = 0;
};

int g_validation_messages = 0;

VKAPI_ATTR VkBool32 VKAPI_CALL debug_callback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                              VkDebugUtilsMessageTypeFlagsEXT, const VkDebugUtilsMessengerCallbackDataEXT* data,
                                              void*) {
    if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
        ++g_validation_messages;
        std::fprintf(stderr, "validation: %s\n", data->pMessage);
    }
    return VK_FALSE;
}

class Host {
public:
    VkInstance instance = VK_NULL_HANDLE;
    VkPhysicalDevice pd = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    VkQueue queue = VK_NULL_HANDLE;
    std::uint32_t family = 0;
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;

    explicit Host(bool validation) {
        VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
        app.pApplicationName = "bnr_pathtracer";
        app.apiVersion = VK_API_VERSION_1_1;
        VkInstanceCreateInfo ici{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
        ici.pApplicationInfo = &app;
        const char* layer = "VK_LAYER_KHRONOS_validation";
        const char* ext = VK_EXT_DEBUG_UTILS_EXTENSION_NAME;
        VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
        VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
        features.enabledValidationFeatureCount = 1;
        features.pEnabledValidationFeatures = enables;
        VkDebugUtilsMessengerCreateInfoEXT mci{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
        mci.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
        mci.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                          VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
        mci.pfnUserCallback = debug_callback;
        if (validation) {
            ici.enabledLayerCount = 1;
            ici.ppEnabledLayerNames = &layer;
            ici.enabledExtensionCount = 1;
            ici.ppEnabledExtensionNames = &ext;
            features.pNext = &mci;  // also reports during vkCreateInstance / vkDestroyInstance
            ici.pNext = &features;
        }
        check(vkCreateInstance(&ici, nullptr, &instance), "vkCreateInstance");
        if (validation) {
            auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
                vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT"));
            if (!create) throw std::runtime_error("vkCreateDebugUtilsMessengerEXT not available");
            check(create(instance, &mci, nullptr, &messenger), "vkCreateDebugUtilsMessengerEXT");
        }
        std::uint32_t count = 0;
        vkEnumeratePhysicalDevices(instance, &count, nullptr);
        if (count == 0) throw std::runtime_error("no Vulkan device");
        std::vector<VkPhysicalDevice> devices(count);
        vkEnumeratePhysicalDevices(instance, &count, devices.data());
        pd = devices[0];
        std::uint32_t nf = 0;
        vkGetPhysicalDeviceQueueFamilyProperties(pd, &nf, nullptr);
        std::vector<VkQueueFamilyProperties> families(nf);
        vkGetPhysicalDeviceQueueFamilyProperties(pd, &nf, families.data());
        family = nf;
        for (std::uint32_t i = 0; i < nf; ++i)
            if (families[i].queueFlags & VK_QUEUE_COMPUTE_BIT) {
                family = i;
                break;
            }
        if (family == nf) throw std::runtime_error("no compute queue");
        float priority = 1.0f;
        VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
        qci.queueFamilyIndex = family;
        qci.queueCount = 1;
        qci.pQueuePriorities = &priority;
        VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
        dci.queueCreateInfoCount = 1;
        dci.pQueueCreateInfos = &qci;
        check(vkCreateDevice(pd, &dci, nullptr, &device), "vkCreateDevice");
        vkGetDeviceQueue(device, family, 0, &queue);
    }
    ~Host() {
        if (device) vkDestroyDevice(device, nullptr);
        if (messenger) {
            auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
                vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT"));
            if (destroy) destroy(instance, messenger, nullptr);
        }
        if (instance) vkDestroyInstance(instance, nullptr);
    }
    Host(const Host&) = delete;
    Host& operator=(const Host&) = delete;

    std::uint32_t memory_type(std::uint32_t bits, VkMemoryPropertyFlags flags) const {
        VkPhysicalDeviceMemoryProperties mp;
        vkGetPhysicalDeviceMemoryProperties(pd, &mp);
        for (std::uint32_t i = 0; i < mp.memoryTypeCount; ++i)
            if ((bits & (1u << i)) && (mp.memoryTypes[i].propertyFlags & flags) == flags) return i;
        throw std::runtime_error("no suitable memory type");
    }

    Image make_image(std::uint32_t w, std::uint32_t h) const {
        Image img;
        VkImageCreateInfo ici{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
        ici.imageType = VK_IMAGE_TYPE_2D;
        ici.format = VK_FORMAT_R32G32B32A32_SFLOAT;
        ici.extent = {w, h, 1};
        ici.mipLevels = ici.arrayLayers = 1;
        ici.samples = VK_SAMPLE_COUNT_1_BIT;
        ici.usage = VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
        check(vkCreateImage(device, &ici, nullptr, &img.image), "vkCreateImage");
        VkMemoryRequirements req;
        vkGetImageMemoryRequirements(device, img.image, &req);
        VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        mai.allocationSize = req.size;
        mai.memoryTypeIndex = memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
        check(vkAllocateMemory(device, &mai, nullptr, &img.memory), "vkAllocateMemory");
        check(vkBindImageMemory(device, img.image, img.memory, 0), "vkBindImageMemory");
        VkImageViewCreateInfo vci{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
        vci.image = img.image;
        vci.viewType = VK_IMAGE_VIEW_TYPE_2D;
        vci.format = ici.format;
        vci.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        check(vkCreateImageView(device, &vci, nullptr, &img.view), "vkCreateImageView");
        return img;
    }
    void destroy(Image& img) const {
        vkDestroyImageView(device, img.view, nullptr);
        vkDestroyImage(device, img.image, nullptr);
        vkFreeMemory(device, img.memory, nullptr);
        img = Image{};
    }

    // Host-visible, coherent: small uploads (scene, mask) and the final read-back.
    Buffer make_buffer(VkDeviceSize size, VkBufferUsageFlags usage) const {
        Buffer b;
        b.size = size;
        VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
        bci.size = size;
        bci.usage = usage;
        check(vkCreateBuffer(device, &bci, nullptr, &b.buffer), "vkCreateBuffer");
        VkMemoryRequirements req;
        vkGetBufferMemoryRequirements(device, b.buffer, &req);
        VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        mai.allocationSize = req.size;
        mai.memoryTypeIndex =
            memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
        check(vkAllocateMemory(device, &mai, nullptr, &b.memory), "vkAllocateMemory");
        check(vkBindBufferMemory(device, b.buffer, b.memory, 0), "vkBindBufferMemory");
        check(vkMapMemory(device, b.memory, 0, VK_WHOLE_SIZE, 0, &b.mapped), "vkMapMemory");
        return b;
    }
    void destroy(Buffer& b) const {
        vkDestroyBuffer(device, b.buffer, nullptr);
        vkFreeMemory(device, b.memory, nullptr);
        b = Buffer{};
    }
};

struct Options {
    std::string scene = "cornell";
    std::string sampler = "white";
    std::string out = "pathtracer-out";
    std::uint32_t size = 256;
    int spp = 64;
    std::uint32_t seed = 1;
    int max_depth = 6;
    int bnr_every = 1;  // record bnr every K frames (and always on the last)
    bool validation = false;
    bool quiet = false;
    bool nee = true;  // next-event estimation at diffuse vertices
    int frames_per_submit = 1;
    // Used by `compare` (not command-line options of the plain mode):
    std::vector<int> snapshots;     // frame counts N at which M1, M2 and bnr's output are read back
    std::string progress = "frame"; // progress line prefix
    bool inner = false;             // a run inside `compare`: no files, no stats line
};

// What a run hands back to `compare`: per snapshot N, the mean (M1), M2 and bnr's output at N.
struct Snapshot {
    int n = 0;
    bnr::ImageF m1, m2, recon;
};
struct RunResult {
    std::vector<Snapshot> snapshots;
    bnr::ImageF m1;  // the final mean
};

// The integer value of option `flag`, which must lie in [lo, hi].
int parse_int(const std::string& flag, const std::string& v, long lo, long hi) {
    char* end = nullptr;
    long x = std::strtol(v.c_str(), &end, 10);
    if (v.empty() || *end != '\0' || x < lo || x > hi)
        throw std::runtime_error(flag + ": expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                                 "], got '" + v + "'");
    return static_cast<int>(x);
}

Options parse(int argc, char** argv) {
    Options o;
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) throw std::runtime_error("missing value after " + a);
            return argv[++i];
        };
        auto integer = [&](int lo, int hi) { return parse_int(a, value(), lo, hi); };
        if (a == "--scene") o.scene = value();
        else if (a == "--sampler") o.sampler = value();
        else if (a == "--out") o.out = value();
        else if (a == "--size") o.size = static_cast<std::uint32_t>(integer(8, 4096));
        else if (a == "--spp") o.spp = integer(1, 1 << 20);
        else if (a == "--seed") o.seed = static_cast<std::uint32_t>(integer(0, 1 << 30));
        else if (a == "--max-depth") o.max_depth = integer(1, 64);
        else if (a == "--bnr-every") o.bnr_every = integer(0, 1 << 20);
        else if (a == "--frames-per-submit") o.frames_per_submit = integer(1, 1024);
        else if (a == "--validation") o.validation = true;
        else if (a == "--quiet") o.quiet = true;
        else if (a == "--nee") {
            const std::string v = value();
            if (v != "on" && v != "off") throw std::runtime_error("--nee: on or off, got '" + v + "'");
            o.nee = v == "on";
        }
        else if (a == "--help" || a == "-h") {
            std::printf(
                "usage: bnr_pathtracer [--scene cornell|fog|caustics] [--size N] [--spp K] [--out DIR]\n"
                "                      [--sampler white|bnds] [--seed S] [--max-depth D] [--bnr-every K]\n"
                "                      [--frames-per-submit F]\n"
                "                      [--nee on|off] [--validation] [--quiet]\n"
                "       bnr_pathtracer compare --help\n");
            std::exit(0);
        } else
            throw std::runtime_error("unknown option '" + a + "' (see --help)");
    }
    if (o.sampler != "white" && o.sampler != "bnds") throw std::runtime_error("--sampler: white or bnds, got '" + o.sampler + "'");
    return o;
}

bnr::ImageF read_image(const Buffer& b, std::size_t index, std::uint32_t w, std::uint32_t h) {
    bnr::ImageF img(static_cast<int>(w), static_cast<int>(h), 4);
    const std::size_t n = static_cast<std::size_t>(w) * h * 4;
    std::memcpy(img.data.data(), static_cast<const float*>(b.mapped) + index * n, n * sizeof(float));
    return img;
}

std::vector<float> plane(const bnr::ImageF& img, int c) {
    std::vector<float> p(img.pixel_count());
    for (std::size_t i = 0; i < p.size(); ++i) p[i] = img.data[i * static_cast<std::size_t>(img.channels) + c];
    return p;
}

int run(const Options& opt, RunResult* result = nullptr) {
    const std::vector<Object> scene = make_scene(opt.scene);
    const std::uint32_t w = opt.size, h = opt.size;
    Host host(opt.validation);
    VkDevice dev = host.device;

    // Images: 0 M1, 1 M2, 2 normal+depth, 3 albedo, 4 position, 5 emission+id, 6 bnr output.
    constexpr int kImages = 7, kTraced = 6;
    std::array<Image, kImages> images;
    for (auto& img : images) img = host.make_image(w, h);

    Buffer objects = host.make_buffer(sizeof(Object) * scene.size(), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    std::memcpy(objects.mapped, scene.data(), sizeof(Object) * scene.size());
    const bnr::Mask& mask = bnr::Mask::builtin();
    Buffer mask_buffer = host.make_buffer(sizeof(float) * mask.values().size(), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    std::memcpy(mask_buffer.mapped, mask.values().data(), sizeof(float) * mask.values().size());
    const VkDeviceSize image_bytes = VkDeviceSize(w) * h * 4 * sizeof(float);
    // The final read-back (every image), then per snapshot M1, M2 and bnr's output.
    const std::size_t snapshot_count = opt.snapshots.size();
    Buffer readback = host.make_buffer(image_bytes * (kImages + 3 * snapshot_count), VK_BUFFER_USAGE_TRANSFER_DST_BIT);
    std::size_t next_snapshot = 0;

    // The trace pipeline.
    std::array<VkDescriptorSetLayoutBinding, 8> bindings{};
    for (std::uint32_t i = 0; i < 8; ++i) {
        bindings[i].binding = i;
        bindings[i].descriptorType = i < 6 ? VK_DESCRIPTOR_TYPE_STORAGE_IMAGE : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        bindings[i].descriptorCount = 1;
        bindings[i].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
    }
    VkDescriptorSetLayoutCreateInfo dslci{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
    dslci.bindingCount = static_cast<std::uint32_t>(bindings.size());
    dslci.pBindings = bindings.data();
    VkDescriptorSetLayout set_layout;
    check(vkCreateDescriptorSetLayout(dev, &dslci, nullptr, &set_layout), "vkCreateDescriptorSetLayout");
    VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(PushConstants)};
    VkPipelineLayoutCreateInfo plci{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    plci.setLayoutCount = 1;
    plci.pSetLayouts = &set_layout;
    plci.pushConstantRangeCount = 1;
    plci.pPushConstantRanges = &range;
    VkPipelineLayout pipeline_layout;
    check(vkCreatePipelineLayout(dev, &plci, nullptr, &pipeline_layout), "vkCreatePipelineLayout");
    VkShaderModuleCreateInfo smci{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    smci.codeSize = sizeof(bnr_spirv_pt_trace);
    smci.pCode = bnr_spirv_pt_trace;
    VkShaderModule module;
    check(vkCreateShaderModule(dev, &smci, nullptr, &module), "vkCreateShaderModule");
    VkComputePipelineCreateInfo cpci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    cpci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
    cpci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    cpci.stage.module = module;
    cpci.stage.pName = "main";
    cpci.layout = pipeline_layout;
    VkPipeline pipeline;
    check(vkCreateComputePipelines(dev, VK_NULL_HANDLE, 1, &cpci, nullptr, &pipeline), "vkCreateComputePipelines");
    vkDestroyShaderModule(dev, module, nullptr);

    VkDescriptorPoolSize pool_sizes[2] = {{VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 6}, {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 2}};
    VkDescriptorPoolCreateInfo dpci{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    dpci.maxSets = 1;
    dpci.poolSizeCount = 2;
    dpci.pPoolSizes = pool_sizes;
    VkDescriptorPool descriptor_pool;
    check(vkCreateDescriptorPool(dev, &dpci, nullptr, &descriptor_pool), "vkCreateDescriptorPool");
    VkDescriptorSetAllocateInfo dsai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    dsai.descriptorPool = descriptor_pool;
    dsai.descriptorSetCount = 1;
    dsai.pSetLayouts = &set_layout;
    VkDescriptorSet set;
    check(vkAllocateDescriptorSets(dev, &dsai, &set), "vkAllocateDescriptorSets");
    std::array<VkDescriptorImageInfo, kTraced> image_infos{};
    std::array<VkDescriptorBufferInfo, 2> buffer_infos{{{objects.buffer, 0, VK_WHOLE_SIZE}, {mask_buffer.buffer, 0, VK_WHOLE_SIZE}}};
    std::array<VkWriteDescriptorSet, 8> writes{};
    for (std::uint32_t i = 0; i < 8; ++i) {
        writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
        writes[i].dstSet = set;
        writes[i].dstBinding = i;
        writes[i].descriptorCount = 1;
        writes[i].descriptorType = bindings[i].descriptorType;
        if (i < 6) {
            image_infos[i] = {VK_NULL_HANDLE, images[i].view, VK_IMAGE_LAYOUT_GENERAL};
            writes[i].pImageInfo = &image_infos[i];
        } else {
            writes[i].pBufferInfo = &buffer_infos[i - 6];
        }
    }
    vkUpdateDescriptorSets(dev, 8, writes.data(), 0, nullptr);

    // Command buffers: a ring of two, so the CPU records frame n+1 while the GPU runs frame n.
    VkCommandPoolCreateInfo cpoolci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    cpoolci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    cpoolci.queueFamilyIndex = host.family;
    VkCommandPool pool;
    check(vkCreateCommandPool(dev, &cpoolci, nullptr, &pool), "vkCreateCommandPool");
    constexpr std::uint32_t kRing = 2;
    std::array<VkCommandBuffer, kRing> cmds{};
    VkCommandBufferAllocateInfo cbai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    cbai.commandPool = pool;
    cbai.commandBufferCount = kRing;
    check(vkAllocateCommandBuffers(dev, &cbai, cmds.data()), "vkAllocateCommandBuffers");
    std::array<VkFence, kRing> fences{};
    for (auto& f : fences) {
        VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
        fci.flags = VK_FENCE_CREATE_SIGNALED_BIT;
        check(vkCreateFence(dev, &fci, nullptr, &f), "vkCreateFence");
    }

    PushConstants pc{};
    pc.width = static_cast<std::int32_t>(w);
    pc.height = static_cast<std::int32_t>(h);
    pc.seed = opt.seed;
    pc.sampler_kind = opt.sampler == "bnds" ? 1 : 0;
    pc.max_depth = opt.max_depth;
    pc.object_count = static_cast<std::int32_t>(scene.size());
    pc.use_medium = opt.scene == "fog" ? 1 : 0;
    pc.sigma_t = 0.5f;
    pc.medium_albedo = 0.85f;
    pc.mask_width = mask.width();
    pc.mask_height = mask.height();
    pc.mask_channels = mask.channels();
    pc.tan_half_fov = std::tan(0.5f * 38.0f * 3.14159265f / 180.0f);
    pc.cam_z = 3.8f;
    pc.use_nee = opt.nee ? 1 : 0;
    pc.environment = opt.scene == "caustics" ? 0.03f : 0.0f;  // a dim uniform sky where rays escape
    const float mmin[4] = {-1, -1, -1, 0}, mmax[4] = {1, 1, 1, 0};
    std::memcpy(pc.medium_min, mmin, sizeof mmin);
    std::memcpy(pc.medium_max, mmax, sizeof mmax);

    const VkImageSubresourceRange color_range{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    const VkFormat f32 = VK_FORMAT_R32G32B32A32_SFLOAT;
    double record_ms = 0;
    bool bnr_recorded = false;
    int messages_before = 0;
    std::chrono::steady_clock::duration frames_time{};
    {
        bnr::ExternalDevice ext{host.instance, host.pd, dev, host.family, host.queue, vkGetInstanceProcAddr, vkGetDeviceProcAddr};
        bnr::Reconstructor reconstructor(bnr::Context::borrow(ext), w, h, mask);
        const bnr::Settings settings{};

        const auto t_start = std::chrono::steady_clock::now();
        // Frames are recorded `frames_per_submit` at a time into one command buffer (default 1:
        // one command buffer, trace + bnr, per frame).
        std::uint32_t submits = 0;
        bool bnr_due = false;
        VkCommandBuffer cmd = VK_NULL_HANDLE;
        std::uint32_t slot = 0;
        auto t_rec = std::chrono::steady_clock::now();
        for (int frame = 0; frame < opt.spp; ++frame) {
            if (cmd == VK_NULL_HANDLE) {
                slot = submits % kRing;
                check(vkWaitForFences(dev, 1, &fences[slot], VK_TRUE, UINT64_MAX), "vkWaitForFences");
                check(vkResetFences(dev, 1, &fences[slot]), "vkResetFences");
                t_rec = std::chrono::steady_clock::now();
                cmd = cmds[slot];
                check(vkResetCommandBuffer(cmd, 0), "vkResetCommandBuffer");
                VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
                begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
                check(vkBeginCommandBuffer(cmd, &begin), "vkBeginCommandBuffer");
            }

            // The accumulators: UNDEFINED -> GENERAL on the first frame; afterwards, the previous
            // frame's trace writes and bnr's reads come before this frame's reads and writes.
            std::array<VkImageMemoryBarrier, kTraced> barriers{};
            for (int i = 0; i < kTraced; ++i) {
                VkImageMemoryBarrier& b = barriers[i];
                b = {VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
                b.srcAccessMask = frame == 0 ? 0 : VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_SHADER_READ_BIT;
                b.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
                b.oldLayout = frame == 0 ? VK_IMAGE_LAYOUT_UNDEFINED : VK_IMAGE_LAYOUT_GENERAL;
                b.newLayout = VK_IMAGE_LAYOUT_GENERAL;
                b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
                b.image = images[i].image;
                b.subresourceRange = color_range;
            }
            vkCmdPipelineBarrier(cmd, frame == 0 ? VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT : VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                                 VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr, 0, nullptr, kTraced, barriers.data());

            // 1 sample per pixel into the running means.
            pc.frame = frame;
            vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline);
            vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_layout, 0, 1, &set, 0, nullptr);
            vkCmdPushConstants(cmd, pipeline_layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(pc), &pc);
            vkCmdDispatch(cmd, (w + 7) / 8, (h + 7) / 8, 1);

            // bnr reconstructs the frame so far, in the same command buffer. Its first barrier
            // orders it after the trace dispatch (the inputs are "in GENERAL when the commands
            // start"; bnr chains from all earlier compute writes).
            // With several frames per command buffer, bnr is recorded once, at the end of the batch
            // (recording it twice in one command buffer trips synchronization validation on
            // bnr's internal images with this version of the library).
            const bool last = frame + 1 == opt.spp;
            const bool batch_end = last || (frame + 1) % opt.frames_per_submit == 0;
            if (opt.bnr_every > 0 && (frame + 1) % opt.bnr_every == 0) bnr_due = true;
            const bool snapshot = next_snapshot < snapshot_count && opt.snapshots[next_snapshot] == frame + 1;
            if (snapshot && !batch_end) throw std::runtime_error("snapshots need one frame per submit");
            if (batch_end && (last || bnr_due || snapshot)) {
                bnr_due = false;
                VkImageMemoryBarrier to_bnr[kTraced];
                for (int i = 0; i < kTraced; ++i) {
                    to_bnr[i] = barriers[i];
                    to_bnr[i].srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
                    to_bnr[i].dstAccessMask = VK_ACCESS_SHADER_READ_BIT;
                    to_bnr[i].oldLayout = VK_IMAGE_LAYOUT_GENERAL;
                }
                vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0,
                                     nullptr, 0, nullptr, kTraced, to_bnr);
                bnr::Inputs in;
                in.mean = {images[0].image, images[0].view, f32, VK_IMAGE_LAYOUT_GENERAL};
                in.second_moment = {images[1].image, images[1].view, f32, VK_IMAGE_LAYOUT_GENERAL};
                in.normal_depth = {images[2].image, images[2].view, f32, VK_IMAGE_LAYOUT_GENERAL};
                in.albedo = {images[3].image, images[3].view, f32, VK_IMAGE_LAYOUT_GENERAL};
                in.position = {images[4].image, images[4].view, f32, VK_IMAGE_LAYOUT_GENERAL};
                in.spp = static_cast<float>(frame + 1);
                in.final_layout = VK_IMAGE_LAYOUT_GENERAL;
                bnr::Outputs out;
                // UNDEFINED only the first time: a later record in the same command buffer must
                // chain from the previous reconstruction's writes (GENERAL).
                out.color = {images[6].image, images[6].view, f32, bnr_recorded ? VK_IMAGE_LAYOUT_GENERAL : VK_IMAGE_LAYOUT_UNDEFINED};
                out.final_layout = VK_IMAGE_LAYOUT_GENERAL;
                reconstructor.record(cmd, in, out, settings);
                bnr_recorded = true;
            }

            if (snapshot) {
                // The accumulators at exactly N samples and bnr's reconstruction of them; the render
                // goes on in the same images, back in GENERAL after the copies.
                const int src_images[3] = {0, 1, 6};
                VkImageMemoryBarrier to_copy[3], back[3];
                for (int k = 0; k < 3; ++k) {
                    to_copy[k] = {VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
                    to_copy[k].srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
                    to_copy[k].dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
                    to_copy[k].oldLayout = VK_IMAGE_LAYOUT_GENERAL;
                    to_copy[k].newLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
                    to_copy[k].srcQueueFamilyIndex = to_copy[k].dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
                    to_copy[k].image = images[src_images[k]].image;
                    to_copy[k].subresourceRange = color_range;
                    back[k] = to_copy[k];
                    back[k].srcAccessMask = 0;  // the copies only read: an execution dependency suffices
                    back[k].dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
                    back[k].oldLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
                    back[k].newLayout = VK_IMAGE_LAYOUT_GENERAL;
                }
                vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0, nullptr, 0,
                                     nullptr, 3, to_copy);
                for (int k = 0; k < 3; ++k) {
                    VkBufferImageCopy region{};
                    region.bufferOffset = image_bytes * static_cast<VkDeviceSize>(kImages + 3 * next_snapshot + k);
                    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
                    region.imageExtent = {w, h, 1};
                    vkCmdCopyImageToBuffer(cmd, images[src_images[k]].image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback.buffer, 1,
                                           &region);
                }
                VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
                to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
                to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
                vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_HOST_BIT,
                                     0, 1, &to_host, 0, nullptr, 3, back);
                ++next_snapshot;
            }

            if (last) {
                // The one read-back: every image into the host-visible buffer.
                std::array<VkImageMemoryBarrier, kImages> to_copy{};
                for (int i = 0; i < kImages; ++i) {
                    to_copy[i] = {VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
                    to_copy[i].srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
                    to_copy[i].dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
                    to_copy[i].oldLayout = VK_IMAGE_LAYOUT_GENERAL;
                    to_copy[i].newLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
                    to_copy[i].srcQueueFamilyIndex = to_copy[i].dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
                    to_copy[i].image = images[i].image;
                    to_copy[i].subresourceRange = color_range;
                }
                vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0, nullptr, 0,
                                     nullptr, kImages, to_copy.data());
                for (int i = 0; i < kImages; ++i) {
                    VkBufferImageCopy region{};
                    region.bufferOffset = image_bytes * static_cast<VkDeviceSize>(i);
                    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
                    region.imageExtent = {w, h, 1};
                    vkCmdCopyImageToBuffer(cmd, images[i].image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback.buffer, 1, &region);
                }
                VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
                to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
                to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
                vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &to_host, 0, nullptr, 0,
                                     nullptr);
            }
            if (batch_end) {
                check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
                record_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_rec).count();
                VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
                si.commandBufferCount = 1;
                si.pCommandBuffers = &cmd;
                check(vkQueueSubmit(host.queue, 1, &si, fences[slot]), "vkQueueSubmit");
                cmd = VK_NULL_HANDLE;
                ++submits;
            }
            const int progress_every = opt.inner ? std::max(16, opt.spp / 16) : 16;
            if (!opt.quiet && ((frame + 1) % progress_every == 0 || (opt.inner && last))) {
                std::printf("%s: %d/%d\n", opt.progress.c_str(), frame + 1, opt.spp);
                std::fflush(stdout);
            }
        }
        check(vkWaitForFences(dev, kRing, fences.data(), VK_TRUE, UINT64_MAX), "vkWaitForFences");
        frames_time = std::chrono::steady_clock::now() - t_start;
        messages_before = g_validation_messages;
    }  // the reconstructor goes before the device
    (void)bnr_recorded;
    (void)messages_before;

    // ---- outputs
    const bnr::ImageF m1 = read_image(readback, 0, w, h), m2 = read_image(readback, 1, w, h),
                      nd = read_image(readback, 2, w, h), albedo = read_image(readback, 3, w, h),
                      position = read_image(readback, 4, w, h), emission = read_image(readback, 5, w, h),
                      recon = read_image(readback, 6, w, h);
    if (result) {
        result->m1 = m1;
        for (std::size_t k = 0; k < snapshot_count; ++k)
            result->snapshots.push_back(Snapshot{opt.snapshots[k], read_image(readback, kImages + 3 * k, w, h),
                                                 read_image(readback, kImages + 3 * k + 1, w, h),
                                                 read_image(readback, kImages + 3 * k + 2, w, h)});
    }
    if (!opt.inner) {
    std::filesystem::create_directories(opt.out);
    bnr::io::ExrImage frame_exr;
    frame_exr.add(m1, {"R", "G", "B"});
    for (int c = 0; c < 3; ++c) frame_exr.set(std::string("m2.") + "RGB"[c], plane(m2, c));
    bnr::io::write_exr(opt.out + "/frame.exr", frame_exr);
    bnr::io::ExrImage gb;
    gb.add(nd, {"normal.X", "normal.Y", "normal.Z", "depth"});
    for (int c = 0; c < 3; ++c) {
        gb.set(std::string("albedo.") + "RGB"[c], plane(albedo, c));
        gb.set(std::string("position.") + "XYZ"[c], plane(position, c));
        gb.set(std::string("emission.") + "RGB"[c], plane(emission, c));
    }
    gb.set("object_id", plane(emission, 3));
    bnr::io::write_exr(opt.out + "/gbuffer.exr", gb);
    bnr::io::ExrImage out_exr;
    out_exr.add(recon, {"R", "G", "B"});
    bnr::io::write_exr(opt.out + "/bnr.exr", out_exr);
    bnr::io::write_png_preview(opt.out + "/mc.png", m1);
    bnr::io::write_png_preview(opt.out + "/bnr.png", recon);
    }

    // Summary values for the tests: mean luminance of M1 and of bnr's output, non-finite counts,
    // the smallest M2 - M1^2 (relative), frame time.
    double lum = 0, lum_bnr = 0, min_var = 1e30;
    std::size_t nonfinite = 0;
    for (std::size_t i = 0; i < m1.pixel_count(); ++i) {
        for (int c = 0; c < 3; ++c) {
            const float a = m1.data[i * 4 + c], b = m2.data[i * 4 + c], r = recon.data[i * 4 + c];
            if (!std::isfinite(a) || !std::isfinite(b) || !std::isfinite(r)) ++nonfinite;
            const double v = double(b) - double(a) * a;
            min_var = std::min(min_var, v / std::max(1e-6, double(b)));
        }
        for (int c = 0; c < 4; ++c)
            if (!std::isfinite(nd.data[i * 4 + c]) || !std::isfinite(position.data[i * 4 + c]) ||
                !std::isfinite(albedo.data[i * 4 + c]))
                ++nonfinite;
        lum += 0.2126 * m1.data[i * 4] + 0.7152 * m1.data[i * 4 + 1] + 0.0722 * m1.data[i * 4 + 2];
        lum_bnr += 0.2126 * recon.data[i * 4] + 0.7152 * recon.data[i * 4 + 1] + 0.0722 * recon.data[i * 4 + 2];
    }
    lum /= double(m1.pixel_count());
    lum_bnr /= double(m1.pixel_count());
    const double total_ms = std::chrono::duration<double, std::milli>(frames_time).count();

    // ---- teardown
    for (auto& fe : fences) vkDestroyFence(dev, fe, nullptr);
    vkDestroyCommandPool(dev, pool, nullptr);
    vkDestroyDescriptorPool(dev, descriptor_pool, nullptr);
    vkDestroyPipeline(dev, pipeline, nullptr);
    vkDestroyPipelineLayout(dev, pipeline_layout, nullptr);
    vkDestroyDescriptorSetLayout(dev, set_layout, nullptr);
    host.destroy(objects);
    host.destroy(mask_buffer);
    host.destroy(readback);
    for (auto& img : images) host.destroy(img);

    if (!opt.inner)
        std::printf("stats: scene=%s sampler=%s size=%u spp=%d frame_ms=%.3f record_ms=%.3f mean_lum=%.6f bnr_mean_lum=%.6f "
                "nonfinite=%zu min_rel_var=%.3g validation_messages=%d\n",
                opt.scene.c_str(), opt.sampler.c_str(), w, opt.spp, total_ms / opt.spp, record_ms / opt.spp, lum, lum_bnr,
                nonfinite, min_var, g_validation_messages);
    return nonfinite == 0 ? 0 : 3;
}

// ---------------------------------------------------------------- compare: the main job
// MC (white sampler) and BNDS rendered progressively, MC + bnr ("ours") reconstructed at each N from
// the accumulators at exactly N samples, against a converged reference rendered by the same tracer
// (white, another seed) and cached.
struct CompareOptions {
    std::string scene = "cornell";
    std::uint32_t size = 128;
    std::vector<int> spp = {4, 16};
    int ref_spp = 1024;
    std::string out = "bnr-compare";
    std::string cache;  // default <out>/cache
    std::uint32_t seed = 1;
    int max_depth = 6;
    bool validation = false;
    bool quiet = false;
};
constexpr const char* kReferenceVersion = "pt1";  // bump when the tracer's output changes

CompareOptions parse_compare(int argc, char** argv) {
    CompareOptions o;
    for (int i = 2; i < argc; ++i) {
        std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) throw std::runtime_error("missing value after " + a);
            return argv[++i];
        };
        auto to_int = [&](const std::string& v, long lo, long hi) { return parse_int(a, v, lo, hi); };
        if (a == "--scene") o.scene = value();
        else if (a == "--size") o.size = static_cast<std::uint32_t>(to_int(value(), 8, 4096));
        else if (a == "--ref-spp") o.ref_spp = to_int(value(), 1, 1 << 20);
        else if (a == "--out") o.out = value();
        else if (a == "--cache") o.cache = value();
        else if (a == "--seed") o.seed = static_cast<std::uint32_t>(to_int(value(), 0, 1 << 29));
        else if (a == "--max-depth") o.max_depth = to_int(value(), 1, 64);
        else if (a == "--validation") o.validation = true;
        else if (a == "--quiet") o.quiet = true;
        else if (a == "--spp") {
            o.spp.clear();
            const std::string v = value();
            std::size_t start = 0;
            while (start <= v.size()) {
                const std::size_t comma = std::min(v.find(',', start), v.size());
                o.spp.push_back(to_int(v.substr(start, comma - start), 1, 1 << 20));
                start = comma + 1;
            }
            std::sort(o.spp.begin(), o.spp.end());
            o.spp.erase(std::unique(o.spp.begin(), o.spp.end()), o.spp.end());
        } else if (a == "--help" || a == "-h") {
            std::printf(
                "usage: bnr_pathtracer compare [--scene cornell|fog|caustics] [--size 128] [--spp 4,16] [--ref-spp 1024]\n"
                "                              [--out bnr-compare] [--cache DIR] [--seed S] [--max-depth D]\n"
                "                              [--validation] [--quiet]\n");
            std::exit(0);
        } else
            throw std::runtime_error("compare: unknown option '" + a + "' (see compare --help)");
    }
    make_scene(o.scene);  // validates the name
    if (o.cache.empty()) o.cache = o.out + "/cache";
    return o;
}

bnr::ImageF rgb_of(const bnr::ImageF& img) {
    bnr::ImageF out(img.width, img.height, 3);
    for (std::size_t i = 0; i < img.pixel_count(); ++i)
        for (int c = 0; c < 3; ++c) out.data[i * 3 + c] = img.data[i * static_cast<std::size_t>(img.channels) + c];
    return out;
}

void write_rgb_exr(const std::string& path, const bnr::ImageF& img) {
    bnr::io::ExrImage e;
    e.add(img, {"R", "G", "B"});
    bnr::io::write_exr(path, e);
}

// MC | BNDS | ours | reference at the same exposure, and below each a 3x nearest-neighbour inset of
// the region around the light and the ceiling.
void write_side_by_side(const std::string& path, const std::vector<const bnr::ImageF*>& panels) {
    const int s = panels[0]->width, gap = 4, zoom = 3;
    const int crop = std::max(4, s / zoom);
    const int cx0 = std::clamp(s / 2 - crop / 2, 0, s - crop), cy0 = std::clamp(s / 5 - crop / 2, 0, s - crop);
    const int n = static_cast<int>(panels.size());
    const int W = n * s + (n - 1) * gap, H = s + gap + crop * zoom;
    std::vector<std::uint8_t> px(static_cast<std::size_t>(W) * H * 3, 48);
    for (int p = 0; p < n; ++p) {
        const std::vector<std::uint8_t> t = bnr::io::tonemap_srgb8(*panels[p], 0.0f);
        const int ch = panels[p]->channels >= 3 ? 3 : 1;
        auto put = [&](int x, int y, int sx, int sy) {
            for (int c = 0; c < 3; ++c)
                px[(static_cast<std::size_t>(y) * W + x) * 3 + c] = t[(static_cast<std::size_t>(sy) * s + sx) * ch + (ch == 3 ? c : 0)];
        };
        const int x0 = p * (s + gap);
        for (int y = 0; y < s; ++y)
            for (int x = 0; x < s; ++x) put(x0 + x, y, x, y);
        for (int y = 0; y < crop * zoom; ++y)
            for (int x = 0; x < crop * zoom; ++x) put(x0 + x, s + gap + y, cx0 + x / zoom, cy0 + y / zoom);
        // the inset's region outlined in the full view (not on the reference's pixels under it: a 1 px frame)
        for (int k = 0; k < crop; ++k)
            for (auto [x, y] : {std::pair{cx0 + k, cy0}, std::pair{cx0 + k, cy0 + crop - 1}, std::pair{cx0, cy0 + k},
                                std::pair{cx0 + crop - 1, cy0 + k}})
                for (int c = 0; c < 3; ++c) px[(static_cast<std::size_t>(y) * W + x0 + x) * 3 + c] = c == 0 ? 255 : 200;
    }
    bnr::io::write_png(path, W, H, 3, px);
}

int run_compare(const CompareOptions& co) {
    const auto t0 = std::chrono::steady_clock::now();
    std::filesystem::create_directories(co.out);
    std::filesystem::create_directories(co.cache);
    Options base;
    base.scene = co.scene;
    base.size = co.size;
    base.seed = co.seed;
    base.max_depth = co.max_depth;
    base.validation = co.validation;
    base.quiet = co.quiet;
    base.inner = true;
    base.bnr_every = 0;
    base.out = co.out;

    // The reference: cached by scene, size, sample count, depth and tracer version.
    char key[256];
    std::snprintf(key, sizeof key, "reference_%s_s%u_spp%d_d%d_%s.exr", co.scene.c_str(), co.size, co.ref_spp, co.max_depth,
                  kReferenceVersion);
    const std::string cached = co.cache + "/" + key;
    bnr::ImageF reference;
    if (std::filesystem::exists(cached)) {
        const bnr::io::ExrImage e = bnr::io::read_exr(cached);
        if (e.width != static_cast<int>(co.size) || e.height != static_cast<int>(co.size))
            throw std::runtime_error(cached + ": unexpected size");
        reference = bnr::ImageF(e.width, e.height, 3);
        for (int c = 0; c < 3; ++c) {
            const auto& pl = e.channel(std::string(1, "RGB"[c]));
            for (std::size_t i = 0; i < pl.size(); ++i) reference.data[i * 3 + c] = pl[i];
        }
        std::printf("reference: cached (%s)\n", cached.c_str());
    } else {
        Options ro = base;
        ro.sampler = "white";
        ro.spp = co.ref_spp;
        ro.seed = co.seed + 7919;  // independent of the compared renders
        ro.progress = "reference";
        RunResult rr;
        const int rc = run(ro, &rr);
        if (rc != 0) return rc;
        reference = rgb_of(rr.m1);
        write_rgb_exr(cached, reference);
        std::printf("reference: rendered %d spp, cached as %s\n", co.ref_spp, cached.c_str());
    }
    std::fflush(stdout);
    write_rgb_exr(co.out + "/reference.exr", reference);

    // MC and BNDS, progressively, snapshot at each N.
    RunResult renders[2];
    const char* samplers[2] = {"white", "bnds"};
    for (int k = 0; k < 2; ++k) {
        Options o = base;
        o.sampler = samplers[k];
        o.spp = co.spp.back();
        o.snapshots = co.spp;
        o.progress = k == 0 ? "mc" : "bnds";
        const int rc = run(o, &renders[k]);
        if (rc != 0) return rc;
    }

    const int tile = bnr::analysis::effective_tile(static_cast<int>(co.size), static_cast<int>(co.size), 64);
    std::printf("\n%-6s %-6s %12s %12s %8s %8s %10s %9s\n", "N", "method", "mse", "pmse_s1", "lf_025", "mse/mc", "pmse_s1/mc",
                "lf_025/mc");
    for (std::size_t k = 0; k < co.spp.size(); ++k) {
        const int n = co.spp[k];
        const bnr::ImageF mc = rgb_of(renders[0].snapshots[k].m1);
        const bnr::ImageF bnds = rgb_of(renders[1].snapshots[k].m1);
        const bnr::ImageF ours = rgb_of(renders[0].snapshots[k].recon);
        const std::string suffix = "_n" + std::to_string(n);
        write_rgb_exr(co.out + "/mc" + suffix + ".exr", mc);
        write_rgb_exr(co.out + "/bnds" + suffix + ".exr", bnds);
        write_rgb_exr(co.out + "/ours" + suffix + ".exr", ours);
        write_side_by_side(co.out + "/compare" + suffix + ".png", {&mc, &bnds, &ours, &reference});

        const bnr::ImageF* methods[3] = {&mc, &bnds, &ours};
        const char* names[3] = {"mc", "bnds", "ours"};
        const std::uint8_t colours[3][3] = {{200, 40, 40}, {40, 110, 220}, {20, 150, 60}};
        std::vector<bnr::analysis::PlotCurve> curves;
        bnr::analysis::ErrorMetrics m[3];
        for (int j = 0; j < 3; ++j) {
            m[j] = bnr::analysis::error_metrics(*methods[j], reference);
            bnr::analysis::PlotCurve curve;
            curve.values = bnr::analysis::radial_power_spectrum(bnr::analysis::luminance_error(*methods[j], reference), tile);
            curve.r = colours[j][0];
            curve.g = colours[j][1];
            curve.b = colours[j][2];
            curve.label = names[j];
            curves.push_back(std::move(curve));
            std::printf("%-6d %-6s %12.5g %12.5g %8.4f %8.3f %10.3f %9.3f\n", n, names[j], m[j].mse, m[j].pmse_s1, m[j].lf_025,
                        m[j].mse / m[0].mse, m[j].pmse_s1 / m[0].pmse_s1, m[j].lf_025 / m[0].lf_025);
        }
        const int pw = 640, ph = 400;
        bnr::io::write_png(co.out + "/spectra" + suffix + ".png", pw, ph, 3, bnr::analysis::plot_radial_spectra(curves, tile, pw, ph));
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("\ncompare: scene=%s size=%u ref_spp=%d time_s=%.1f validation_messages=%d out=%s\n", co.scene.c_str(), co.size,
                co.ref_spp, seconds, g_validation_messages, co.out.c_str());
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    int status = 0;
    try {
        const bool compare = argc > 1 && std::string(argv[1]) == "compare";
        bool validation = false;
        if (compare) {
            const CompareOptions co = parse_compare(argc, argv);
            validation = co.validation;
            status = run_compare(co);
        } else {
            const Options opt = parse(argc, argv);
            validation = opt.validation;
            status = run(opt);
        }
        if (validation && g_validation_messages > 0) {
            std::fprintf(stderr, "bnr_pathtracer: %d validation message(s)\n", g_validation_messages);
            status = 2;
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bnr_pathtracer: error: %s\n", e.what());
        return 1;
    }
    return status;
}
