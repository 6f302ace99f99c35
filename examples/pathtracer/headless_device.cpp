#include "headless_device.hpp"

#include <stdexcept>
#include <vector>

#include "validation.hpp"

namespace bnr::pt {

int HeadlessDevice::validation_messages() { return validation_message_count(); }

HeadlessDevice::HeadlessDevice(bool validation) {
    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.pApplicationName = "bnr_pathtracer";
    app.apiVersion = VK_API_VERSION_1_1;
    VkInstanceCreateInfo ici{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    ici.pApplicationInfo = &app;
    std::vector<const char*> extensions;
    ValidationSetup setup;
    if (validation) enable_validation(ici, extensions, setup);
    ici.enabledExtensionCount = static_cast<std::uint32_t>(extensions.size());
    ici.ppEnabledExtensionNames = extensions.data();
    check(vkCreateInstance(&ici, nullptr, &instance), "vkCreateInstance");
    try {
        if (validation) messenger_ = create_validation_messenger(instance, setup);
        std::uint32_t count = 0;
        vkEnumeratePhysicalDevices(instance, &count, nullptr);
        if (count == 0) throw std::runtime_error("no Vulkan device");
        std::vector<VkPhysicalDevice> devices(count);
        vkEnumeratePhysicalDevices(instance, &count, devices.data());
        physical = devices[0];
        std::uint32_t nf = 0;
        vkGetPhysicalDeviceQueueFamilyProperties(physical, &nf, nullptr);
        std::vector<VkQueueFamilyProperties> families(nf);
        vkGetPhysicalDeviceQueueFamilyProperties(physical, &nf, families.data());
        queue_family = nf;
        for (std::uint32_t i = 0; i < nf; ++i)
            if (families[i].queueFlags & VK_QUEUE_COMPUTE_BIT) {
                queue_family = i;
                break;
            }
        if (queue_family == nf) throw std::runtime_error("no compute queue");
        device = create_single_queue_device(physical, queue_family);
        vkGetDeviceQueue(device, queue_family, 0, &queue);
    } catch (...) {
        release();
        throw;
    }
}

HeadlessDevice::~HeadlessDevice() { release(); }

void HeadlessDevice::release() {
    if (device) vkDestroyDevice(device, nullptr);
    if (instance) destroy_validation_messenger(instance, messenger_);
    if (instance) vkDestroyInstance(instance, nullptr);
    device = VK_NULL_HANDLE;
    messenger_ = VK_NULL_HANDLE;
    instance = VK_NULL_HANDLE;
}

}  // namespace bnr::pt
