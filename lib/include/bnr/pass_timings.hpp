#pragma once
// GPU times of the passes of one reconstruction (Reconstructor::set_pass_timing), from timestamp
// queries written between the passes.
#include <string>
#include <vector>

namespace bnr {

struct PassTime {
    std::string name;     // "upload", "prepare", "level 0 trial", "level 0 risk", "level 0 tiles", "level 0", ...,
                          // "level reuse", "level checkpoint" (Reconstructor::set_level_reuse),
                          // "remap", "noise balance", "emission balance", "download"
    double ms = 0.0;      // GPU time from the end of the previous pass to the end of this one
    int dispatches = 0;   // the commands it took (a balance cascade is several)
};

struct PassTimings {
    // False until a command buffer recorded with timing enabled has finished executing (or when
    // timing is off): then `passes` is empty.
    bool available = false;
    std::vector<PassTime> passes;  // in the order they ran
    double total_ms = 0.0;         // sum of `passes`
    // The sum of the passes whose name starts with `prefix` ("level" gives every a-trous level with
    // its trial and risk passes).
    double sum(const std::string& prefix) const;
};

}  // namespace bnr
