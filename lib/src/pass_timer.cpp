#include "pass_timer.hpp"

#include <algorithm>

#include "bnr/context.hpp"
#include "bnr/error.hpp"
#include "device_functions.hpp"

namespace bnr {

namespace {
// Enough for 16 levels with trial and risk passes, both balance cascades, upload and download.
constexpr std::uint32_t kQueries = 256;
}  // namespace

void PassTimer::create(const Context& ctx) {
    if (pool_) return;
    const DeviceFunctions& fn = ctx.functions();
    std::uint32_t n = 0;
    fn.vkGetPhysicalDeviceQueueFamilyProperties(ctx.physical_device(), &n, nullptr);
    std::vector<VkQueueFamilyProperties> families(n);
    fn.vkGetPhysicalDeviceQueueFamilyProperties(ctx.physical_device(), &n, families.data());
    const std::uint32_t bits = ctx.queue_family() < n ? families[ctx.queue_family()].timestampValidBits : 0;
    if (bits == 0)
        throw Error(ErrorCode::Unsupported, "pass timing: the device's queue family " + std::to_string(ctx.queue_family()) +
                                                " has no timestamps (timestampValidBits = 0)");
    VkPhysicalDeviceProperties props;
    fn.vkGetPhysicalDeviceProperties(ctx.physical_device(), &props);
    period_ns_ = props.limits.timestampPeriod;
    valid_mask_ = bits >= 64 ? ~std::uint64_t{0} : ((std::uint64_t{1} << bits) - 1);
    VkQueryPoolCreateInfo ci{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    ci.queryType = VK_QUERY_TYPE_TIMESTAMP;
    ci.queryCount = kQueries;
    check_vk(fn.vkCreateQueryPool(ctx.device(), &ci, nullptr, &pool_), "vkCreateQueryPool");
    capacity_ = kQueries;
}

void PassTimer::destroy(const Context& ctx) {
    if (pool_) ctx.functions().vkDestroyQueryPool(ctx.device(), pool_, nullptr);
    pool_ = VK_NULL_HANDLE;
    names_.clear();
    open_ = false;
}

void PassTimer::begin(const Context& ctx, VkCommandBuffer cmd) {
    const DeviceFunctions& fn = ctx.functions();
    fn.vkCmdResetQueryPool(cmd, pool_, 0, capacity_);
    fn.vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, pool_, 0);
    names_.clear();
    open_ = true;
}

void PassTimer::mark(const Context& ctx, VkCommandBuffer cmd, const char* name) {
    if (!open_ || names_.size() + 1 >= capacity_) return;
    names_.emplace_back(name);
    ctx.functions().vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, pool_,
                                        static_cast<std::uint32_t>(names_.size()));
}

PassTimings PassTimer::read(const Context& ctx) const {
    PassTimings t;
    if (!pool_ || names_.empty()) return t;
    const std::uint32_t count = static_cast<std::uint32_t>(names_.size()) + 1;
    std::vector<std::uint64_t> data(2 * static_cast<std::size_t>(count));  // value, availability
    const VkResult r = ctx.functions().vkGetQueryPoolResults(
        ctx.device(), pool_, 0, count, data.size() * sizeof(std::uint64_t), data.data(), 2 * sizeof(std::uint64_t),
        VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WITH_AVAILABILITY_BIT);
    if (r == VK_NOT_READY) return t;
    check_vk(r, "vkGetQueryPoolResults");
    for (std::uint32_t i = 0; i < count; ++i)
        if (data[2 * i + 1] == 0) return t;
    t.available = true;
    for (std::size_t i = 0; i < names_.size(); ++i) {
        const std::uint64_t a = data[2 * i] & valid_mask_, b = data[2 * (i + 1)] & valid_mask_;
        const double ms = static_cast<double>((b - a) & valid_mask_) * period_ns_ * 1e-6;
        if (!t.passes.empty() && t.passes.back().name == names_[i]) {
            t.passes.back().ms += ms;
            t.passes.back().dispatches += 1;
        } else {
            t.passes.push_back({names_[i], ms, 1});
        }
        t.total_ms += ms;
    }
    return t;
}

double PassTimings::sum(const std::string& prefix) const {
    double s = 0.0;
    for (const PassTime& p : passes)
        if (p.name.compare(0, prefix.size(), prefix) == 0) s += p.ms;
    return s;
}

}  // namespace bnr
