// run() never waits forever: a device that does not finish within the wait timeout is an Error
// saying so (a hung submission, simulated with a timeout shorter than the work), the next run()
// waits for the unfinished one before touching its staging, and gives the right image.
#include <gtest/gtest.h>

#include <chrono>
#include <string>

#include "bnr/reconstructor.hpp"
#include "support/error_text.hpp"
#include "support/gpu_test.hpp"
#include "support/synthetic_frame.hpp"

namespace bnr::test {
namespace {

class DeviceWait : public GpuTest {};

TEST_F(DeviceWait, ARunThatDoesNotFinishInTimeIsAnErrorAndTheNextRunWaitsForIt) {
    const synthetic::Scene sc = small_scene(192, 160);
    const HostFrame f = frame_of(sc);
    const Settings s;
    Reconstructor fresh(ctx, 192, 160);
    const std::vector<float> want = fresh.run(f, s, HostOutputs::color_only()).color.data;

    Reconstructor rec(ctx, 192, 160);
    EXPECT_EQ(rec.wait_timeout(), std::chrono::minutes(10)) << "the default";
    rec.run(f, s, HostOutputs::color_only());  // pipelines and staging ready: the next run is all device work
    rec.set_wait_timeout(std::chrono::microseconds(1));
    const std::string m = error_text([&] { rec.run(f, s, HostOutputs::color_only()); }, ErrorCode::VulkanError);
    EXPECT_TRUE(contains(m, "the device did not finish the reconstruction within 0.000001 s")) << m;
    EXPECT_TRUE(contains(m, "the next run() waits for it first")) << m;
    rec.set_wait_timeout(std::chrono::minutes(10));
    EXPECT_EQ(rec.run(f, s, HostOutputs::color_only()).color.data, want) << "after a timeout the next run is whole";

    EXPECT_TRUE(contains(error_text([&] { rec.set_wait_timeout(std::chrono::nanoseconds(10)); }, ErrorCode::InvalidArgument),
                         "at least 1 microsecond"));
}

}  // namespace
}  // namespace bnr::test
