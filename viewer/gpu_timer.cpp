#include "gpu_timer.hpp"

#include "vk_util.hpp"

namespace bnr::viewer {

GpuTimer::GpuTimer(VkDevice device, float period_ns, std::uint32_t marks) : device_(device), period_ns_(period_ns), marks_(marks) {
    if (period_ns_ <= 0) return;
    VkQueryPoolCreateInfo qpci{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    qpci.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qpci.queryCount = marks_;
    bnr::pt::check(vkCreateQueryPool(device_, &qpci, nullptr, &pool_), "vkCreateQueryPool");
}

GpuTimer::~GpuTimer() {
    if (pool_) vkDestroyQueryPool(device_, pool_, nullptr);
}

void GpuTimer::record_reset(VkCommandBuffer cmd) {
    if (pool_) vkCmdResetQueryPool(cmd, pool_, 0, marks_);
}

void GpuTimer::record_mark(VkCommandBuffer cmd, std::uint32_t mark) {
    if (!pool_) return;
    vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, pool_, mark);
    if (mark == marks_ - 1) recorded_ = true;
}

void GpuTimer::collect() {
    if (!pool_ || !recorded_) return;
    std::array<std::uint64_t, kMaxMarks> t{};
    if (vkGetQueryPoolResults(device_, pool_, 0, marks_, sizeof(std::uint64_t) * marks_, t.data(), sizeof(std::uint64_t),
                              VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT) != VK_SUCCESS)
        return;
    for (std::uint32_t i = 0; i + 1 < marks_; ++i)
        durations_[i] = t[i + 1] >= t[i] ? double(t[i + 1] - t[i]) * period_ns_ * 1e-6 : 0.0;
    recorded_ = false;
}

}  // namespace bnr::viewer
