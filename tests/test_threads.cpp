// Threads: Reconstructors sharing one Context run() from two threads at once (Context::submit
// serialises the queue; the validation layer's thread-safety checks would report a race), and one
// Reconstructor used from two threads refuses the second caller instead of racing.
#include <gtest/gtest.h>

#include <atomic>
#include <string>
#include <thread>
#include <vector>

#include "bnr/bnr.hpp"
#include "bnr/synthetic/scene.hpp"
#include "support/gpu_test.hpp"
#include "support/synthetic_frame.hpp"

namespace {

using bnr::test::GpuTest;

class Threads : public GpuTest {};

using bnr::test::frame_of;

bnr::synthetic::Scene scene(std::uint64_t seed) { return bnr::test::small_scene(64, 48, seed); }

TEST_F(Threads, TwoReconstructorsOnOneContextRunAtOnce) {
    const bnr::synthetic::Scene a = scene(1), b = scene(2);
    bnr::Reconstructor ra(ctx, 64, 48), rb(ctx, 64, 48);
    const bnr::Settings s;
    const std::vector<float> want_a = ra.run(frame_of(a), s, bnr::HostOutputs::color_only()).color.data;
    const std::vector<float> want_b = rb.run(frame_of(b), s, bnr::HostOutputs::color_only()).color.data;
    ASSERT_NE(want_a, want_b);
    std::atomic<int> wrong{0};
    auto work = [&](bnr::Reconstructor& r, const bnr::synthetic::Scene& sc, const std::vector<float>& want) {
        for (int i = 0; i < 6; ++i)
            if (r.run(frame_of(sc), s, bnr::HostOutputs::color_only()).color.data != want) ++wrong;
    };
    std::thread ta(work, std::ref(ra), std::cref(a), std::cref(want_a));
    std::thread tb(work, std::ref(rb), std::cref(b), std::cref(want_b));
    ta.join();
    tb.join();
    EXPECT_EQ(wrong.load(), 0) << "every concurrent run gives the sequential result";
}

TEST_F(Threads, OneReconstructorFromTwoThreadsRefusesTheSecondCaller) {
    const bnr::synthetic::Scene a = scene(3);
    bnr::Reconstructor rec(ctx, 64, 48);
    const bnr::Settings s;
    const std::vector<float> want = rec.run(frame_of(a), s, bnr::HostOutputs::color_only()).color.data;
    std::atomic<int> ok{0}, refused{0}, wrong{0};
    auto work = [&] {
        for (int i = 0; i < 12; ++i) {
            try {
                if (rec.run(frame_of(a), s, bnr::HostOutputs::color_only()).color.data == want)
                    ++ok;
                else
                    ++wrong;
            } catch (const bnr::Error& e) {
                if (e.code() == bnr::ErrorCode::InvalidArgument &&
                    std::string(e.what()).find("two threads at once") != std::string::npos)
                    ++refused;
                else
                    ++wrong;
            }
        }
    };
    std::thread t1(work), t2(work);
    t1.join();
    t2.join();
    EXPECT_EQ(wrong.load(), 0) << "a call either runs alone and gives the result, or is refused by name";
    EXPECT_EQ(ok.load() + refused.load(), 24);
    EXPECT_GE(ok.load(), 1);
    std::printf("one reconstructor, two threads: %d runs, %d refused\n", ok.load(), refused.load());
    // Afterwards the reconstructor is free again.
    EXPECT_EQ(rec.run(frame_of(a), s, bnr::HostOutputs::color_only()).color.data, want);
}

}  // namespace
