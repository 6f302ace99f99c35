#pragma once
// A Context is the Vulkan device bnr runs on: either its own (standalone) or the host's (embedded).
// In embedded mode bnr reaches Vulkan only through the host's vkGetInstanceProcAddr /
// vkGetDeviceProcAddr and never touches global state.
#include <chrono>
#include <functional>
#include <memory>
#include <string>

#include <vulkan/vulkan.h>

namespace bnr {

struct DeviceFunctions;  // the function table, internal

struct ContextOptions {
    // Select a device by a case-insensitive substring of its name ("llvmpipe", "NVIDIA", ...).
    // Empty: the BNR_DEVICE environment variable if set, else the first discrete or integrated
    // GPU, else the first device (lavapipe on a machine without a GPU).
    std::string device;
    // Enable VK_LAYER_KHRONOS_validation (with synchronization validation). Every message goes to
    // on_validation_message; without a callback messages go to stderr.
    bool validation = false;
    std::function<void(const std::string&)> on_validation_message;
};

// What a host hands bnr in embedded mode. The queue is optional: it is only needed for the
// convenience path (Reconstructor::run), never for record().
struct ExternalDevice {
    VkInstance instance = VK_NULL_HANDLE;
    VkPhysicalDevice physical_device = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    std::uint32_t queue_family = 0;
    VkQueue queue = VK_NULL_HANDLE;
    PFN_vkGetInstanceProcAddr get_instance_proc_addr = nullptr;
    PFN_vkGetDeviceProcAddr get_device_proc_addr = nullptr;
};

class Context {
public:
    // Creates its own instance and device. Throws bnr::Error(DeviceNotFound) if nothing matches.
    static std::shared_ptr<Context> create(const ContextOptions& options = {});
    // Borrows the host's device; the host keeps ownership and must outlive the Context.
    static std::shared_ptr<Context> borrow(const ExternalDevice& device);

    ~Context();
    Context(const Context&) = delete;
    Context& operator=(const Context&) = delete;

    const std::string& device_name() const;
    bool owns_device() const;
    VkDevice device() const;
    VkPhysicalDevice physical_device() const;
    std::uint32_t queue_family() const;
    VkQueue queue() const;  // VK_NULL_HANDLE for a borrowed device given without a queue
    // Submits to queue(), serialised with every other submission bnr makes through this Context (a
    // VkQueue must not be used from two threads at once), so Reconstructors sharing a Context may
    // run() from different threads. A host that submits to the same queue itself must not do so while
    // a run() is in flight on another thread. Returns the vkQueueSubmit result.
    VkResult submit(const VkSubmitInfo& info, VkFence fence) const;
    const DeviceFunctions& functions() const;
    // Number of validation messages seen so far (standalone with validation only).
    std::size_t validation_message_count() const;

    // For Reconstructor: objects still in use by a submission that has not finished (its wait
    // timed out) when their owner went away. `release` destroys them once `fence` has signalled:
    // checked without waiting by release_finished() (each new Reconstructor calls it) and, waiting
    // at most `timeout`, when the Context ends. If the device never finishes they are left to the
    // process's exit (destroying what the device may still use is undefined), and an own device is
    // then not destroyed either.
    void release_after(VkFence fence, std::chrono::nanoseconds timeout, std::function<void(const Context&)> release) const;
    void release_finished() const;

    struct State;
    explicit Context(std::unique_ptr<State> state);

private:
    std::unique_ptr<State> state_;
};

}  // namespace bnr
