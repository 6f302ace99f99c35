// Device failures lavapipe cannot produce on demand, simulated where bnr meets the device: the
// host's vkGetDeviceProcAddr (ExternalDevice) hands bnr a vkAllocateMemory that refuses for lack of
// device memory, or a vkWaitForFences that reports a lost device or never sees a fence signal (a
// hung device) (docs/reliability.md).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <cstdio>
#include <cstring>
#include <string>

#include <vulkan/vulkan.h>

#include "bnr/reconstructor.hpp"
#include "support/synthetic_frame.hpp"
#include "support/vulkan_host.hpp"

namespace {

std::atomic<bool> g_refuse_allocations{false};
std::atomic<bool> g_lose_device{false};
PFN_vkAllocateMemory g_allocate = nullptr;
PFN_vkWaitForFences g_wait = nullptr;

VKAPI_ATTR VkResult VKAPI_CALL refusing_allocate(VkDevice device, const VkMemoryAllocateInfo* info,
                                                 const VkAllocationCallbacks* allocator, VkDeviceMemory* memory) {
    if (g_refuse_allocations) return VK_ERROR_OUT_OF_DEVICE_MEMORY;
    return g_allocate(device, info, allocator, memory);
}

std::atomic<bool> g_hang{false};
std::atomic<int> g_unbounded_waits{0};
std::atomic<std::uint64_t> g_longest_hung_wait{0};

VKAPI_ATTR VkResult VKAPI_CALL losing_wait(VkDevice device, uint32_t count, const VkFence* fences, VkBool32 all,
                                           uint64_t timeout) {
    if (timeout == UINT64_MAX) ++g_unbounded_waits;  // what a hung device would never return from
    if (g_hang) {
        // A hung device: no fence ever signals (lavapipe finishes the work anyway, unseen).
        std::uint64_t seen = g_longest_hung_wait.load();
        while (timeout > seen && !g_longest_hung_wait.compare_exchange_weak(seen, timeout)) {
        }
        return VK_TIMEOUT;
    }
    const VkResult r = g_wait(device, count, fences, all, timeout);  // the work itself finishes
    return g_lose_device ? VK_ERROR_DEVICE_LOST : r;
}

VKAPI_ATTR PFN_vkVoidFunction VKAPI_CALL faulty_device_proc_addr(VkDevice device, const char* name) {
    if (std::strcmp(name, "vkAllocateMemory") == 0) {
        g_allocate = reinterpret_cast<PFN_vkAllocateMemory>(vkGetDeviceProcAddr(device, name));
        return reinterpret_cast<PFN_vkVoidFunction>(refusing_allocate);
    }
    if (std::strcmp(name, "vkWaitForFences") == 0) {
        g_wait = reinterpret_cast<PFN_vkWaitForFences>(vkGetDeviceProcAddr(device, name));
        return reinterpret_cast<PFN_vkVoidFunction>(losing_wait);
    }
    return vkGetDeviceProcAddr(device, name);
}

std::string error_of(bnr::ErrorCode want, const auto& fn) {
    try {
        fn();
    } catch (const bnr::Error& e) {
        EXPECT_EQ(e.code(), want) << e.what();
        return e.what();
    }
    ADD_FAILURE() << "no bnr::Error";
    return "";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

}  // namespace

TEST(DeviceFaults, AnAllocationTheDeviceRefusesIsAnOutOfMemoryErrorWithItsSize) {
    bnr::test::VulkanHost h;
    bnr::test::create_host(h);
    ASSERT_FALSE(HasFatalFailure());
    {
        bnr::ExternalDevice ext = h.external();
        ext.get_device_proc_addr = faulty_device_proc_addr;
        auto ctx = bnr::Context::borrow(ext);
        g_refuse_allocations = true;
        const std::string msg = error_of(bnr::ErrorCode::OutOfMemory, [&] { bnr::Reconstructor rec(ctx, 64, 48); });
        g_refuse_allocations = false;
        EXPECT_TRUE(contains(msg, "vkAllocateMemory (")) << msg;
        EXPECT_TRUE(contains(msg, "out of device memory for ")) << msg;
        EXPECT_TRUE(contains(msg, " bytes)")) << msg;
        std::printf("%s\n", msg.c_str());
        // Nothing was left half-made (the validation layer reports undestroyed objects at
        // vkDestroyDevice), and the Context is still usable once the device has memory again.
        const bnr::synthetic::Scene sc = bnr::test::small_scene(64, 48);
        bnr::Reconstructor rec(ctx, 64, 48);
        EXPECT_EQ(rec.run(bnr::test::frame_of(sc), bnr::Settings{}).color.width, 64);
    }
    bnr::test::destroy_host(h);
}

TEST(DeviceFaults, ALostDeviceIsAnErrorNamingIt) {
    bnr::test::VulkanHost h;
    bnr::test::create_host(h);
    ASSERT_FALSE(HasFatalFailure());
    {
        bnr::ExternalDevice ext = h.external();
        ext.get_device_proc_addr = faulty_device_proc_addr;
        auto ctx = bnr::Context::borrow(ext);
        const bnr::synthetic::Scene sc = bnr::test::small_scene(40, 30);
        bnr::Reconstructor rec(ctx, 40, 30);
        ASSERT_EQ(rec.run(bnr::test::frame_of(sc), bnr::Settings{}).color.width, 40);
        g_lose_device = true;
        const std::string msg =
            error_of(bnr::ErrorCode::VulkanError, [&] { rec.run(bnr::test::frame_of(sc), bnr::Settings{}); });
        g_lose_device = false;
        EXPECT_TRUE(contains(msg, "VK_ERROR_DEVICE_LOST")) << msg;
        EXPECT_TRUE(contains(msg, "create a new one")) << msg;
    }
    bnr::test::destroy_host(h);
}

TEST(DeviceFaults, OnAHungDeviceNoWaitIsUnboundedAndWhatWasLeftRunningIsFreedOnceItFinishes) {
    bnr::test::VulkanHost h;
    bnr::test::create_host(h);
    ASSERT_FALSE(HasFatalFailure());
    g_unbounded_waits = 0;
    {
        bnr::ExternalDevice ext = h.external();
        ext.get_device_proc_addr = faulty_device_proc_addr;
        auto ctx = bnr::Context::borrow(ext);
        const bnr::synthetic::Scene sc = bnr::test::small_scene(40, 30);
        const std::chrono::seconds timeout(2);
        auto timed_out = std::make_unique<bnr::Reconstructor>(ctx, 40, 30);
        auto left_running = std::make_unique<bnr::Reconstructor>(ctx, 40, 30);
        for (auto* rec : {timed_out.get(), left_running.get()}) {
            rec->set_wait_timeout(timeout);
            ASSERT_EQ(rec->run(bnr::test::frame_of(sc), bnr::Settings{}).color.width, 40);
        }

        // A run() on the hung device: an error after the timeout, and the destructor does not
        // wait again (a poll).
        g_hang = true;
        const std::string msg =
            error_of(bnr::ErrorCode::VulkanError, [&] { timed_out->run(bnr::test::frame_of(sc), bnr::Settings{}); });
        EXPECT_TRUE(contains(msg, "the device did not finish ")) << msg;
        EXPECT_TRUE(contains(msg, " within 2.0")) << msg;
        g_longest_hung_wait = 0;
        timed_out.reset();
        EXPECT_EQ(g_longest_hung_wait.load(), 0u) << "the destructor after a timed-out run() waits again";

        // A Reconstructor destroyed while its last submission looks unfinished waits at most its
        // timeout. (Its last run() finished; the hang makes the fence look unsignalled.)
        g_longest_hung_wait = 0;
        left_running.reset();
        EXPECT_EQ(g_longest_hung_wait.load(), static_cast<std::uint64_t>(std::chrono::nanoseconds(timeout).count()));

        // While the device hangs, a new Reconstructor leaves the leftovers alone (a poll).
        g_longest_hung_wait = 0;
        { bnr::Reconstructor another(ctx, 8, 8); }
        EXPECT_EQ(g_longest_hung_wait.load(), 0u);

        // The device recovers: the Context's end frees both leftovers (destroy_host fails the test
        // on any object left undestroyed at vkDestroyDevice).
        g_hang = false;
        ctx.reset();
    }
    EXPECT_EQ(g_unbounded_waits.load(), 0) << "a wait without a timeout";
    bnr::test::destroy_host(h);
}
