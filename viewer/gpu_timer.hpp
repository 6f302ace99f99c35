// GPU time per pass from timestamp queries: marks written in the frame's command buffer, read
// after its fence. On devices without timestamps every duration reads 0.
#pragma once

#include <array>
#include <cstdint>

#include <vulkan/vulkan.h>

namespace bnr::viewer {

class GpuTimer {
public:
    static constexpr std::uint32_t kMaxMarks = 8;

    GpuTimer(VkDevice device, float period_ns, std::uint32_t marks);
    ~GpuTimer();
    GpuTimer(const GpuTimer&) = delete;
    GpuTimer& operator=(const GpuTimer&) = delete;

    void record_reset(VkCommandBuffer cmd);
    void record_mark(VkCommandBuffer cmd, std::uint32_t mark);
    // After the fence: the milliseconds between consecutive marks (durations[i] = mark i+1 - mark i).
    void collect();
    double duration_ms(std::uint32_t i) const { return durations_[i]; }

private:
    VkDevice device_;
    float period_ns_;
    VkQueryPool pool_ = VK_NULL_HANDLE;
    bool recorded_ = false;
    std::uint32_t marks_;
    std::array<double, kMaxMarks - 1> durations_{};
};

}  // namespace bnr::viewer
