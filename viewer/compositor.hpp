// Draws the canvas: a full-window triangle whose fragment shader (composite.frag) reads the display
// images (RGBA32F storage images, GENERAL) and writes the tone-mapped views into a canvas image of
// the window's size and format. The canvas is redrawn only when what it shows changed; every frame
// copies it into the swapchain image, and the UI is drawn over that.
#pragma once

#include <cstdint>

#include <vulkan/vulkan.h>

#include "view_state.hpp"
#include "vk_util.hpp"

namespace bnr::viewer {

// The images a canvas is made of (views of RGBA32F images in GENERAL).
struct CompositeInputs {
    VkImageView mc = VK_NULL_HANDLE, ours = VK_NULL_HANDLE, reference = VK_NULL_HANDLE, mean = VK_NULL_HANDLE,
                variance = VK_NULL_HANDLE;
    std::uint32_t width = 0, height = 0;
    bool has_reference = false;
    bool operator==(const CompositeInputs&) const = default;
};

class Compositor {
public:
    Compositor(const bnr::pt::DeviceRef& device, VkFormat format);
    ~Compositor();
    Compositor(const Compositor&) = delete;
    Compositor& operator=(const Compositor&) = delete;

    // Points the descriptors at these images (no command buffer using them may be pending).
    void set_inputs(const CompositeInputs& inputs);
    // (Re)creates the canvas for a window size (no command buffer using it may be pending).
    void resize(VkExtent2D extent);
    VkExtent2D extent() const { return extent_; }
    // Records the canvas pass; the canvas ends in TRANSFER_SRC_OPTIMAL.
    void record(VkCommandBuffer cmd, const ViewState& view, bool has_content);
    // Records the copy of the canvas into `target` (a swapchain image of the same size and format, any
    // layout, contents discarded), which ends in COLOR_ATTACHMENT_OPTIMAL for the UI pass.
    void record_copy(VkCommandBuffer cmd, VkImage target) const;
    bool drawn() const { return drawn_; }

private:
    void destroy_canvas();

    bnr::pt::DeviceRef device_ref_;
    VkDevice device_;
    VkFormat format_;
    VkRenderPass render_pass_ = VK_NULL_HANDLE;
    VkImage canvas_ = VK_NULL_HANDLE;
    VkImageView canvas_view_ = VK_NULL_HANDLE;
    VkDeviceMemory canvas_memory_ = VK_NULL_HANDLE;
    VkFramebuffer framebuffer_ = VK_NULL_HANDLE;
    VkExtent2D extent_{};
    bool drawn_ = false;  // the canvas holds a drawing (else it is cleared before its first copy)
    VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
    VkPipelineLayout pipeline_layout_ = VK_NULL_HANDLE;
    VkPipeline pipeline_ = VK_NULL_HANDLE;
    VkDescriptorPool descriptor_pool_ = VK_NULL_HANDLE;
    VkDescriptorSet set_ = VK_NULL_HANDLE;
    CompositeInputs inputs_;
};

}  // namespace bnr::viewer
