#include "swapchain.hpp"

#include <algorithm>
#include <stdexcept>

namespace bnr::viewer {

using bnr::pt::check;

Swapchain::Swapchain(const VulkanDevice& device, std::uint32_t width, std::uint32_t height, bool vsync)
    : device_(device), vsync_(vsync) {
    std::uint32_t n = 0;
    vkGetPhysicalDeviceSurfaceFormatsKHR(device.physical, device.surface, &n, nullptr);
    std::vector<VkSurfaceFormatKHR> formats(n);
    vkGetPhysicalDeviceSurfaceFormatsKHR(device.physical, device.surface, &n, formats.data());
    // UNORM formats: the compositor writes sRGB-encoded values itself, and ImGui's colours are sRGB.
    for (VkFormat want : {VK_FORMAT_B8G8R8A8_UNORM, VK_FORMAT_R8G8B8A8_UNORM})
        for (const VkSurfaceFormatKHR& f : formats)
            if (format_ == VK_FORMAT_UNDEFINED && f.format == want) {
                format_ = f.format;
                color_space_ = f.colorSpace;
            }
    if (format_ == VK_FORMAT_UNDEFINED) throw std::runtime_error("the surface offers neither B8G8R8A8_UNORM nor R8G8B8A8_UNORM");

    VkAttachmentDescription color{};
    color.format = format_;
    color.samples = VK_SAMPLE_COUNT_1_BIT;
    color.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;  // the canvas, copied in before the pass
    color.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    color.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
    color.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    color.initialLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    color.finalLayout = VK_IMAGE_LAYOUT_PRESENT_SRC_KHR;
    VkAttachmentReference ref{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkSubpassDescription subpass{};
    subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
    subpass.colorAttachmentCount = 1;
    subpass.pColorAttachments = &ref;
    // The copy of the canvas into the image (transfer) happens before the pass draws over it.
    VkSubpassDependency dep{};
    dep.srcSubpass = VK_SUBPASS_EXTERNAL;
    dep.dstSubpass = 0;
    dep.srcStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT;
    dep.dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    dep.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    dep.dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    VkRenderPassCreateInfo rpci{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
    rpci.attachmentCount = 1;
    rpci.pAttachments = &color;
    rpci.subpassCount = 1;
    rpci.pSubpasses = &subpass;
    rpci.dependencyCount = 1;
    rpci.pDependencies = &dep;
    check(vkCreateRenderPass(device.device, &rpci, nullptr, &render_pass_), "vkCreateRenderPass");
    create(width, height);
}

Swapchain::~Swapchain() {
    destroy_images();
    if (swapchain_) vkDestroySwapchainKHR(device_.device, swapchain_, nullptr);
    if (render_pass_) vkDestroyRenderPass(device_.device, render_pass_, nullptr);
}

void Swapchain::recreate(std::uint32_t width, std::uint32_t height) {
    destroy_images();
    create(width, height);
}

void Swapchain::destroy_images() {
    for (VkFramebuffer fb : framebuffers_) vkDestroyFramebuffer(device_.device, fb, nullptr);
    for (VkImageView v : views_) vkDestroyImageView(device_.device, v, nullptr);
    for (VkSemaphore s : render_finished_) vkDestroySemaphore(device_.device, s, nullptr);
    framebuffers_.clear();
    views_.clear();
    render_finished_.clear();
    images_.clear();
}

void Swapchain::create(std::uint32_t width, std::uint32_t height) {
    VkSurfaceCapabilitiesKHR caps;
    check(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(device_.physical, device_.surface, &caps), "vkGetPhysicalDeviceSurfaceCapabilitiesKHR");
    if (caps.currentExtent.width != UINT32_MAX) extent_ = caps.currentExtent;
    else
        extent_ = {std::clamp(width, caps.minImageExtent.width, caps.maxImageExtent.width),
                   std::clamp(height, caps.minImageExtent.height, caps.maxImageExtent.height)};
    const VkImageUsageFlags need = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
    if ((caps.supportedUsageFlags & need) != need) throw std::runtime_error("the swapchain cannot be a copy destination");
    can_read_back_ = (caps.supportedUsageFlags & VK_IMAGE_USAGE_TRANSFER_SRC_BIT) != 0;

    VkPresentModeKHR mode = VK_PRESENT_MODE_FIFO_KHR;  // always available
    if (!vsync_) {
        std::uint32_t n = 0;
        vkGetPhysicalDeviceSurfacePresentModesKHR(device_.physical, device_.surface, &n, nullptr);
        std::vector<VkPresentModeKHR> modes(n);
        vkGetPhysicalDeviceSurfacePresentModesKHR(device_.physical, device_.surface, &n, modes.data());
        for (VkPresentModeKHR m : modes)
            if (m == VK_PRESENT_MODE_IMMEDIATE_KHR || (m == VK_PRESENT_MODE_MAILBOX_KHR && mode == VK_PRESENT_MODE_FIFO_KHR)) mode = m;
    }
    min_image_count_ = std::max(2u, caps.minImageCount);
    std::uint32_t count = min_image_count_ + 1;
    if (caps.maxImageCount > 0) count = std::min(count, caps.maxImageCount);

    VkSwapchainKHR old = swapchain_;
    VkSwapchainCreateInfoKHR sci{VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR};
    sci.surface = device_.surface;
    sci.minImageCount = count;
    sci.imageFormat = format_;
    sci.imageColorSpace = color_space_;
    sci.imageExtent = extent_;
    sci.imageArrayLayers = 1;
    sci.imageUsage = need | (can_read_back_ ? VK_IMAGE_USAGE_TRANSFER_SRC_BIT : 0);
    sci.imageSharingMode = VK_SHARING_MODE_EXCLUSIVE;
    sci.preTransform = caps.currentTransform;
    sci.compositeAlpha = VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR;
    sci.presentMode = mode;
    sci.clipped = VK_TRUE;
    sci.oldSwapchain = old;
    check(vkCreateSwapchainKHR(device_.device, &sci, nullptr, &swapchain_), "vkCreateSwapchainKHR");
    if (old) vkDestroySwapchainKHR(device_.device, old, nullptr);

    std::uint32_t n = 0;
    vkGetSwapchainImagesKHR(device_.device, swapchain_, &n, nullptr);
    images_.resize(n);
    vkGetSwapchainImagesKHR(device_.device, swapchain_, &n, images_.data());
    for (VkImage img : images_) {
        VkImageViewCreateInfo vci{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
        vci.image = img;
        vci.viewType = VK_IMAGE_VIEW_TYPE_2D;
        vci.format = format_;
        vci.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        VkImageView view;
        check(vkCreateImageView(device_.device, &vci, nullptr, &view), "vkCreateImageView");
        views_.push_back(view);
        VkFramebufferCreateInfo fci{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
        fci.renderPass = render_pass_;
        fci.attachmentCount = 1;
        fci.pAttachments = &view;
        fci.width = extent_.width;
        fci.height = extent_.height;
        fci.layers = 1;
        VkFramebuffer fb;
        check(vkCreateFramebuffer(device_.device, &fci, nullptr, &fb), "vkCreateFramebuffer");
        framebuffers_.push_back(fb);
        VkSemaphoreCreateInfo semci{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
        VkSemaphore s;
        check(vkCreateSemaphore(device_.device, &semci, nullptr, &s), "vkCreateSemaphore");
        render_finished_.push_back(s);
    }
}

}  // namespace bnr::viewer
