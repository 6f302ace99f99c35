#pragma once
// The benchmark's yardstick: a trivial compute pass on bnr's device (trivial_pass.comp) over
// images of the benchmark's size, timed with GPU timestamps.
#include <cstdint>
#include <memory>

#include "bnr/context.hpp"

namespace bnr_bench {

class TrivialPass {
public:
    TrivialPass(std::shared_ptr<bnr::Context> ctx, std::uint32_t width, std::uint32_t height);
    ~TrivialPass();
    TrivialPass(const TrivialPass&) = delete;
    TrivialPass& operator=(const TrivialPass&) = delete;
    // Submits the pass once, waits, and returns its GPU time in ms (timestamps around the dispatch).
    double run_ms();

    struct State;

private:
    std::unique_ptr<State> state_;
};

}  // namespace bnr_bench
