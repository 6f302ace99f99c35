// The window's swapchain with its render pass (the UI, drawn over the canvas that was copied into
// the image first: load op LOAD) and one framebuffer per image.
#pragma once

#include <cstdint>
#include <vector>

#include <vulkan/vulkan.h>

#include "vulkan_device.hpp"

namespace bnr::viewer {

class Swapchain {
public:
    Swapchain(const VulkanDevice& device, std::uint32_t width, std::uint32_t height, bool vsync);
    ~Swapchain();
    Swapchain(const Swapchain&) = delete;
    Swapchain& operator=(const Swapchain&) = delete;

    // Recreates the swapchain for a new window size (the device must be idle). The render pass is kept.
    void recreate(std::uint32_t width, std::uint32_t height);

    VkSwapchainKHR handle() const { return swapchain_; }
    VkRenderPass render_pass() const { return render_pass_; }
    VkFormat format() const { return format_; }
    bool bgra() const { return format_ == VK_FORMAT_B8G8R8A8_UNORM; }
    bool can_read_back() const { return can_read_back_; }  // TRANSFER_SRC usage (screenshots, PNG export)
    VkExtent2D extent() const { return extent_; }
    std::uint32_t image_count() const { return static_cast<std::uint32_t>(images_.size()); }
    std::uint32_t min_image_count() const { return min_image_count_; }
    VkImage image(std::uint32_t i) const { return images_[i]; }
    VkFramebuffer framebuffer(std::uint32_t i) const { return framebuffers_[i]; }
    // Signalled when image i's commands finish; waited on by its present.
    VkSemaphore render_finished(std::uint32_t i) const { return render_finished_[i]; }

private:
    void create(std::uint32_t width, std::uint32_t height);
    void destroy_images();

    const VulkanDevice& device_;
    bool vsync_ = true;
    VkSwapchainKHR swapchain_ = VK_NULL_HANDLE;
    VkRenderPass render_pass_ = VK_NULL_HANDLE;
    VkFormat format_ = VK_FORMAT_UNDEFINED;
    VkColorSpaceKHR color_space_ = VK_COLOR_SPACE_SRGB_NONLINEAR_KHR;
    bool can_read_back_ = false;
    VkExtent2D extent_{};
    std::uint32_t min_image_count_ = 2;
    std::vector<VkImage> images_;
    std::vector<VkImageView> views_;
    std::vector<VkFramebuffer> framebuffers_;
    std::vector<VkSemaphore> render_finished_;
};

}  // namespace bnr::viewer
