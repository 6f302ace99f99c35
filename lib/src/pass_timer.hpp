#pragma once
// Timestamp queries between a reconstruction's passes (Reconstructor::set_pass_timing): one
// timestamp when the frame starts and one after each pass, in a query pool the reconstructor owns.
#include <cstdint>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "bnr/pass_timings.hpp"

namespace bnr {

class Context;

class PassTimer {
public:
    // Creates the query pool; throws Error(Unsupported) if the context's queue family has no
    // timestamps.
    void create(const Context& ctx);
    void destroy(const Context& ctx);
    bool created() const { return pool_ != VK_NULL_HANDLE; }

    // Resets the queries and writes the start timestamp; marks count until `close()`.
    void begin(const Context& ctx, VkCommandBuffer cmd);
    // A timestamp once every command recorded so far has finished, the time since the previous
    // one counted for `name` (consecutive marks of one name add up). Marks beyond the pool's
    // capacity are dropped: the passes after them go untimed.
    void mark(const Context& ctx, VkCommandBuffer cmd, const char* name);
    void close() { open_ = false; }

    // The times of the last frame begun, if it has executed.
    PassTimings read(const Context& ctx) const;

private:
    VkQueryPool pool_ = VK_NULL_HANDLE;
    std::uint32_t capacity_ = 0;
    std::uint64_t valid_mask_ = 0;
    double period_ns_ = 1.0;
    bool open_ = false;
    std::vector<std::string> names_;  // names_[i]: the pass that ends at query i + 1
};

}  // namespace bnr
