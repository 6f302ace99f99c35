// The viewer's main loop: one frame in flight; per frame it records, into one command buffer, the
// source's work (tracing), bnr's reconstruction when inputs or settings changed, read-backs when
// needed, the canvas when what it shows changed, and the UI over it.
#pragma once

#include <memory>

#include "options.hpp"

namespace bnr::viewer {

class ViewerApp {
public:
    explicit ViewerApp(const Options& options);
    ~ViewerApp();
    ViewerApp(const ViewerApp&) = delete;
    ViewerApp& operator=(const ViewerApp&) = delete;

    // Runs until the window closes (or the automation step finishes); returns the exit code.
    int run();

    struct Impl;

private:
    std::unique_ptr<Impl> impl_;
};

// The checks that need no window: the scene name, that input files exist. Throws with a message.
void check_inputs(const Options& options);

}  // namespace bnr::viewer
