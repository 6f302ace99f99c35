#pragma once
// The message of the bnr::Error a call throws, checking its code: a test failure if the call
// throws something else or nothing.
#include <gtest/gtest.h>

#include <exception>
#include <functional>
#include <string>

#include "bnr/error.hpp"

namespace bnr::test {

inline std::string error_text(const std::function<void()>& f, ErrorCode expected) {
    try {
        f();
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), expected) << e.what();
        return e.what();
    } catch (const std::exception& e) {
        ADD_FAILURE() << "not a bnr::Error: " << e.what();
        return e.what();
    }
    ADD_FAILURE() << "no error thrown";
    return {};
}

inline bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

}  // namespace bnr::test
