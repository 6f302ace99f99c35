// A host that owns its instance, device and command buffer: its own work, bnr's record(), more
// of its own work, one submit. Must be clean under synchronization validation.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <vulkan/vulkan.h>

#include "bnr/pass_plan.hpp"
#include "bnr/reconstructor.hpp"
#include "bnr/reference.hpp"
#include "support/vulkan_host.hpp"

namespace {

using bnr::test::barrier;
using bnr::test::destroy;
using bnr::test::HostImage;
using bnr::test::make_image;

#define VK_OK(call) ASSERT_EQ((call), VK_SUCCESS) << #call

// Recorded twice into the one command buffer, as a host with two views would.
TEST(Embedding, HostCommandBufferIsCleanUnderSynchronizationValidation) {
    bnr::test::VulkanHost h;
    bnr::test::create_host(h);
    ASSERT_FALSE(HasFatalFailure());

    const std::uint32_t w = 37, hgt = 21;
    {
        auto ctx = bnr::Context::borrow(h.external());
        EXPECT_FALSE(ctx->owns_device());
        bnr::Reconstructor rec(ctx, w, hgt);
        rec.set_pass_timing(true);  // timestamps in the host's command buffer must be clean too
        EXPECT_FALSE(rec.pass_timings().available);
        rec.set_level_reuse(true);  // and the checkpoint's copies, taken and used in one command buffer

        HostImage mean = make_image(h, w, hgt), m2 = make_image(h, w, hgt), nd = make_image(h, w, hgt),
                  out = make_image(h, w, hgt);
        VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
        bci.size = VkDeviceSize(w) * hgt * 16;
        bci.usage = VK_BUFFER_USAGE_TRANSFER_DST_BIT;
        VkBuffer readback;
        VK_OK(vkCreateBuffer(h.device, &bci, nullptr, &readback));
        VkMemoryRequirements req;
        vkGetBufferMemoryRequirements(h.device, readback, &req);
        VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        mai.allocationSize = req.size;
        mai.memoryTypeIndex = h.memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
        VkDeviceMemory readback_mem;
        VK_OK(vkAllocateMemory(h.device, &mai, nullptr, &readback_mem));
        VK_OK(vkBindBufferMemory(h.device, readback, readback_mem, 0));

        VkCommandPoolCreateInfo cpci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
        VkCommandPool pool;
        VK_OK(vkCreateCommandPool(h.device, &cpci, nullptr, &pool));
        VkCommandBufferAllocateInfo cbai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
        cbai.commandPool = pool;
        cbai.commandBufferCount = 1;
        VkCommandBuffer cmd;
        VK_OK(vkAllocateCommandBuffers(h.device, &cbai, &cmd));
        VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
        VK_OK(vkBeginCommandBuffer(cmd, &begin));

        // The host's own work: "render" constant inputs by clearing its images.
        const VkClearColorValue mean_value{{0.5f, 0.25f, 1.0f, 1.0f}};
        const VkClearColorValue m2_value{{0.5f, 0.25f, 3.0f, 1.0f}};
        const VkClearColorValue nd_value{{0.0f, 0.0f, 1.0f, 2.0f}};
        VkImageSubresourceRange range{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        for (auto [img, value] : {std::pair{&mean, mean_value}, std::pair{&m2, m2_value}, std::pair{&nd, nd_value}}) {
            barrier(cmd, img->image, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                    VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, 0, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT);
            vkCmdClearColorImage(cmd, img->image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &value, 1, &range);
        }

        bnr::Inputs in;
        in.mean = {mean.image, mean.view, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL};
        in.second_moment = {m2.image, m2.view, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL};
        in.normal_depth = {nd.image, nd.view, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL};
        in.spp = 2.0f;
        bnr::Outputs outputs;
        outputs.color = {out.image, out.view, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_LAYOUT_UNDEFINED};
        outputs.final_layout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
        bnr::Settings first_settings;
        first_settings.mask_offset_x = 17;
        first_settings.sigma0 = 8.0f;  // sigma^2 24 at N = 2: three full levels, as the default's 38
        rec.record(cmd, in, outputs, first_settings);
        // A second reconstruction in the same command buffer (e.g. a second view or a debug pass):
        // the images are now in the layouts the first call left them in.
        bnr::Inputs in_again = in;
        for (bnr::ImageRef* r : {&in_again.mean, &in_again.second_moment, &in_again.normal_depth}) r->layout = in.final_layout;
        in_again.same_as_previous = true;  // only the settings changed: the three levels are taken
        bnr::Outputs outputs_again = outputs;
        outputs_again.color.layout = outputs.final_layout;
        bnr::Settings settings;
        rec.record(cmd, in_again, outputs_again, settings);
        EXPECT_EQ(rec.reused_levels(), 3);

        // More of the host's own work: read the output back, which bnr left in TRANSFER_SRC_OPTIMAL
        // behind a barrier, so the host needs none of its own.
        VkBufferImageCopy region{};
        region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        region.imageExtent = {w, hgt, 1};
        vkCmdCopyImageToBuffer(cmd, out.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback, 1, &region);
        VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
        to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &to_host, 0, nullptr, 0, nullptr);
        VK_OK(vkEndCommandBuffer(cmd));
        VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
        si.commandBufferCount = 1;
        si.pCommandBuffers = &cmd;
        VK_OK(vkQueueSubmit(h.queue, 1, &si, VK_NULL_HANDLE));
        VK_OK(vkQueueWaitIdle(h.queue));

        // The timings are those of the last record(): its passes only, no upload or download.
        const bnr::PassTimings timings = rec.pass_timings();
        ASSERT_TRUE(timings.available);
        ASSERT_FALSE(timings.passes.empty());
        EXPECT_EQ(timings.passes.front().name, "prepare");
        const bnr::PassPlan plan = bnr::plan_passes(settings, in.spp);
        // + the levels' copy, the levels not taken, noise match, remap, noise balance, fallback, energy
        ASSERT_EQ(plan.dispatched_levels, 4);
        EXPECT_EQ(timings.passes.size(), 1 + 1 + 4 * static_cast<std::size_t>(plan.dispatched_levels - 3) + 5);
        EXPECT_EQ(timings.passes[1].name, "level reuse");
        EXPECT_EQ(timings.passes.back().name, "energy");
        for (const bnr::PassTime& p : timings.passes) EXPECT_GE(p.ms, 0.0) << p.name;

        // Against the CPU reference on the same constant inputs.
        bnr::ImageF hm(w, hgt, 4), hm2(w, hgt, 4), hnd(w, hgt, 4);
        for (std::size_t i = 0; i < hm.pixel_count(); ++i)
            for (int c = 0; c < 4; ++c) {
                hm.data[i * 4 + c] = mean_value.float32[c];
                hm2.data[i * 4 + c] = m2_value.float32[c];
                hnd.data[i * 4 + c] = nd_value.float32[c];
            }
        bnr::HostFrame frame;
        frame.mean = &hm;
        frame.second_moment = &hm2;
        frame.normal_depth = &hnd;
        frame.spp = 2.0f;
        bnr::HostResult expected = bnr::reference::reconstruct(frame, settings);
        void* mapped = nullptr;
        VK_OK(vkMapMemory(h.device, readback_mem, 0, VK_WHOLE_SIZE, 0, &mapped));
        const float* got = static_cast<const float*>(mapped);
        double worst = 0.0;
        for (std::size_t i = 0; i < expected.color.data.size(); ++i)
            worst = std::max(worst, std::abs(double(got[i]) - expected.color.data[i]));
        EXPECT_LT(worst, 1e-4);
        vkUnmapMemory(h.device, readback_mem);

        vkDestroyCommandPool(h.device, pool, nullptr);
        vkDestroyBuffer(h.device, readback, nullptr);
        vkFreeMemory(h.device, readback_mem, nullptr);
        for (HostImage* img : {&mean, &m2, &nd, &out}) destroy(h, *img);
    }
    bnr::test::destroy_host(h);
}

// Two Reconstructors on one borrowed Context, each recorded by its own thread into its own command
// buffers at the same time, the host submitting to its queue under its own lock (docs/api.md,
// "Threads"). The validation layer's thread checks would report two threads in one object; every
// frame must equal the CPU reference of that thread's inputs.
TEST(Embedding, TwoThreadsRecordTwoReconstructorsOfOneContextAtOnce) {
    bnr::test::VulkanHost h;
    bnr::test::create_host(h);
    ASSERT_FALSE(HasFatalFailure());
    const std::uint32_t w = 29, hgt = 17;
    std::mutex queue_lock;  // the host's own: bnr does not submit on the record path
    std::atomic<int> frames_right{0}, frames_wrong{0}, failures{0};
    {
        auto ctx = bnr::Context::borrow(h.external());
        auto work = [&](int thread) {
            bnr::Reconstructor rec(ctx, w, hgt);
            const float k = 1.0f + 0.5f * static_cast<float>(thread);
            const VkClearColorValue mean_value{{0.5f * k, 0.25f, 1.0f, 1.0f}};
            const VkClearColorValue m2_value{{0.5f * k * k * 1.5f, 0.25f, 3.0f, 1.0f}};
            const VkClearColorValue nd_value{{0.0f, 0.0f, 1.0f, 2.0f * k}};
            bnr::ImageF hm(w, hgt, 4), hm2(w, hgt, 4), hnd(w, hgt, 4);
            for (std::size_t i = 0; i < hm.pixel_count(); ++i)
                for (int c = 0; c < 4; ++c) {
                    hm.data[i * 4 + c] = mean_value.float32[c];
                    hm2.data[i * 4 + c] = m2_value.float32[c];
                    hnd.data[i * 4 + c] = nd_value.float32[c];
                }
            bnr::HostFrame frame;
            frame.mean = &hm;
            frame.second_moment = &hm2;
            frame.normal_depth = &hnd;
            frame.spp = 4.0f;
            bnr::Settings settings;
            settings.mask_offset_x = 3 * thread;
            const bnr::HostResult expected = bnr::reference::reconstruct(frame, settings);

            HostImage mean = make_image(h, w, hgt), m2 = make_image(h, w, hgt), nd = make_image(h, w, hgt),
                      out = make_image(h, w, hgt);
            VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
            bci.size = VkDeviceSize(w) * hgt * 16;
            bci.usage = VK_BUFFER_USAGE_TRANSFER_DST_BIT;
            VkBuffer readback = VK_NULL_HANDLE;
            vkCreateBuffer(h.device, &bci, nullptr, &readback);
            VkMemoryRequirements req;
            vkGetBufferMemoryRequirements(h.device, readback, &req);
            VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
            mai.allocationSize = req.size;
            mai.memoryTypeIndex =
                h.memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
            VkDeviceMemory readback_mem = VK_NULL_HANDLE;
            vkAllocateMemory(h.device, &mai, nullptr, &readback_mem);
            vkBindBufferMemory(h.device, readback, readback_mem, 0);
            VkCommandPoolCreateInfo cpci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
            VkCommandPool pool = VK_NULL_HANDLE;
            vkCreateCommandPool(h.device, &cpci, nullptr, &pool);
            VkCommandBufferAllocateInfo cbai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
            cbai.commandPool = pool;
            cbai.commandBufferCount = 1;
            VkCommandBuffer cmd = VK_NULL_HANDLE;
            vkAllocateCommandBuffers(h.device, &cbai, &cmd);
            VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
            VkFence fence = VK_NULL_HANDLE;
            vkCreateFence(h.device, &fci, nullptr, &fence);

            for (int frame_index = 0; frame_index < 4; ++frame_index) {
                vkResetCommandPool(h.device, pool, 0);
                VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
                begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
                vkBeginCommandBuffer(cmd, &begin);
                VkImageSubresourceRange range{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
                for (auto [img, value] : {std::pair{&mean, mean_value}, std::pair{&m2, m2_value}, std::pair{&nd, nd_value}}) {
                    barrier(cmd, img->image, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                            VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_ACCESS_SHADER_READ_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT,
                            VK_ACCESS_TRANSFER_WRITE_BIT);
                    vkCmdClearColorImage(cmd, img->image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &value, 1, &range);
                }
                bnr::Inputs in;
                in.mean = {mean.image, mean.view, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL};
                in.second_moment = {m2.image, m2.view, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL};
                in.normal_depth = {nd.image, nd.view, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL};
                in.spp = 4.0f;
                bnr::Outputs outputs;
                outputs.color = {out.image, out.view, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_LAYOUT_UNDEFINED};
                outputs.final_layout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
                try {
                    rec.record(cmd, in, outputs, settings);
                } catch (const bnr::Error& e) {
                    ADD_FAILURE() << "thread " << thread << ": " << e.what();
                    ++failures;
                    break;
                }
                VkBufferImageCopy region{};
                region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
                region.imageExtent = {w, hgt, 1};
                vkCmdCopyImageToBuffer(cmd, out.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback, 1, &region);
                VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
                to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
                to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
                vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &to_host, 0,
                                     nullptr, 0, nullptr);
                vkEndCommandBuffer(cmd);
                VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
                si.commandBufferCount = 1;
                si.pCommandBuffers = &cmd;
                {
                    std::lock_guard<std::mutex> lock(queue_lock);
                    vkQueueSubmit(h.queue, 1, &si, fence);
                }
                vkWaitForFences(h.device, 1, &fence, VK_TRUE, UINT64_MAX);
                vkResetFences(h.device, 1, &fence);
                void* mapped = nullptr;
                vkMapMemory(h.device, readback_mem, 0, VK_WHOLE_SIZE, 0, &mapped);
                const float* got = static_cast<const float*>(mapped);
                double worst = 0.0;
                for (std::size_t i = 0; i < expected.color.data.size(); ++i)
                    worst = std::max(worst, std::abs(double(got[i]) - expected.color.data[i]));
                vkUnmapMemory(h.device, readback_mem);
                (worst < 1e-4 ? frames_right : frames_wrong)++;
            }
            vkDestroyFence(h.device, fence, nullptr);
            vkDestroyCommandPool(h.device, pool, nullptr);
            vkDestroyBuffer(h.device, readback, nullptr);
            vkFreeMemory(h.device, readback_mem, nullptr);
            for (HostImage* img : {&mean, &m2, &nd, &out}) destroy(h, *img);
        };
        std::thread a(work, 0), b(work, 1);
        a.join();
        b.join();
    }
    EXPECT_EQ(failures.load(), 0);
    EXPECT_EQ(frames_wrong.load(), 0) << "frames that differ from the CPU reference of their thread's inputs";
    EXPECT_EQ(frames_right.load(), 8);
    bnr::test::destroy_host(h);
}

}  // namespace
