#pragma once
// Shared by every GPU test: one standalone context on lavapipe with the validation layer and
// synchronization validation on; a test fails if any validation message arrived while it ran.
#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "bnr/context.hpp"

namespace bnr::test {

struct ValidationLog {
    std::mutex mutex;
    std::vector<std::string> messages;
};

inline ValidationLog& validation_log() {
    static ValidationLog log;
    return log;
}

inline std::shared_ptr<Context> gpu_context() {
    static std::shared_ptr<Context> ctx = [] {
#ifdef BNR_TEST_SHADER_CACHE
        setenv("MESA_SHADER_CACHE_DIR", BNR_TEST_SHADER_CACHE, 0);  // repeatable JIT timings, no ~/.cache
#endif
        ContextOptions options;
        options.validation = true;
        options.on_validation_message = [](const std::string& m) {
            std::lock_guard<std::mutex> lock(validation_log().mutex);
            validation_log().messages.push_back(m);
        };
        return Context::create(options);
    }();
    return ctx;
}

class GpuTest : public ::testing::Test {
protected:
    void SetUp() override {
        ctx = gpu_context();
        std::lock_guard<std::mutex> lock(validation_log().mutex);
        first_message = validation_log().messages.size();
    }
    void TearDown() override {
        std::lock_guard<std::mutex> lock(validation_log().mutex);
        auto& m = validation_log().messages;
        for (std::size_t i = first_message; i < m.size(); ++i) ADD_FAILURE() << "validation message: " << m[i];
    }
    std::shared_ptr<Context> ctx;
    std::size_t first_message = 0;
};

}  // namespace bnr::test
