// bnr_viewer: the interactive viewer (docs/viewer.md). Exit codes: 0 success, 1 bad input or a
// failure (with a message), 3 validation messages seen with --validation.
#include <cstdio>
#include <exception>

#include "gpu_commands.hpp"
#include "options.hpp"
#include "viewer_app.hpp"
#include "vulkan_device.hpp"

int main(int argc, char** argv) {
    try {
        const bnr::viewer::Options options = bnr::viewer::parse_options(argc, argv);
        bnr::viewer::check_inputs(options);  // before a window opens: bad input fails fast without a display
        bnr::viewer::set_device_timeout(options.device_timeout_s);
        int rc = 0;
        {
            bnr::viewer::ViewerApp app(options);
            rc = app.run();
        }
        // Messages seen while tearing down count too.
        if (options.validation && rc == 0 && bnr::viewer::VulkanDevice::validation_messages() > 0) {
            std::printf("validation messages after teardown: %d\n", bnr::viewer::VulkanDevice::validation_messages());
            rc = 3;
        }
        return rc;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bnr_viewer: error: %s\n", e.what());
        return 1;
    }
}
