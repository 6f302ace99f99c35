// A size the device cannot hold fails before anything is allocated, with an Error(OutOfMemory)
// naming the size, the memory it needs and the device's heap: at construction for the record
// path's images, at the first run() for the convenience path's own. (lavapipe allocates lazily:
// without the check 8192^2 would be "allocated" and fail later, in the middle of a frame.)
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>

#include "bnr/reconstructor.hpp"
#include "support/error_text.hpp"
#include "support/gpu_test.hpp"
#include "support/synthetic_frame.hpp"

namespace bnr::test {
namespace {

class DeviceMemory : public GpuTest {
protected:
    VkDeviceSize largest_device_local_heap() const {
        VkPhysicalDeviceMemoryProperties props;
        vkGetPhysicalDeviceMemoryProperties(ctx->physical_device(), &props);
        VkDeviceSize largest = 0;
        for (std::uint32_t i = 0; i < props.memoryHeapCount; ++i)
            if (props.memoryHeaps[i].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
                largest = std::max(largest, props.memoryHeaps[i].size);
        return largest;
    }
};

TEST_F(DeviceMemory, AFrameTooLargeForTheDeviceIsRefusedByNameBeforeAllocating) {
    const VkDeviceSize heap = largest_device_local_heap();
    ASSERT_GT(heap, 0u);
    // 242 bytes a pixel for the record path: a square side that needs more than the heap.
    const auto side = static_cast<std::uint32_t>(std::ceil(std::sqrt(static_cast<double>(heap) / 240.0))) + 64;
    if (side > 16384) GTEST_SKIP() << "this device's heap holds any frame up to 16384^2";
    const std::string m = error_text([&] { Reconstructor rec(ctx, side, side); }, ErrorCode::OutOfMemory);
    const std::string size = std::to_string(side) + " x " + std::to_string(side);
    EXPECT_TRUE(contains(m, "Reconstructor " + size + " needs ")) << m;
    EXPECT_TRUE(contains(m, "MiB of device memory, more than the " + std::to_string((heap + (1u << 20) - 1) >> 20) +
                                " MiB of the device's largest device-local heap"))
        << m;
    EXPECT_TRUE(contains(m, ctx->device_name())) << m;
    std::printf("%s\n", m.c_str());
}

TEST_F(DeviceMemory, RunChecksItsOwnImagesToo) {
    const VkDeviceSize heap = largest_device_local_heap();
    // Between 242 and 454 bytes a pixel: the record path fits, the record path and run()'s do not.
    const auto w = static_cast<std::uint32_t>(std::sqrt(static_cast<double>(heap) / 300.0));
    if (w > 16384) GTEST_SKIP() << "this device's heap holds run() at any frame up to 16384^2";
    Reconstructor rec(ctx, w, w);
    const synthetic::Scene sc = small_scene(8, 8);
    HostFrame f = frame_of(sc);  // the wrong size, but the memory check comes first
    const std::string m = error_text([&] { rec.run(f, Settings{}); }, ErrorCode::OutOfMemory);
    EXPECT_TRUE(contains(m, "Reconstructor::run at " + std::to_string(w) + " x " + std::to_string(w))) << m;
    std::printf("%s\n", m.c_str());
}

TEST_F(DeviceMemory, SidesOutsideOneTo16384AreRefusedByName) {
    for (const auto& [w, h] : {std::pair<std::uint32_t, std::uint32_t>{16385, 1}, {1, 16385}, {0, 8}, {8, 0}}) {
        const std::string m = error_text([&] { Reconstructor rec(ctx, w, h); }, ErrorCode::InvalidArgument);
        EXPECT_TRUE(contains(m, std::to_string(w) + "x" + std::to_string(h) + " is out of range (1..16384 per side)")) << m;
    }
}

}  // namespace
}  // namespace bnr::test
