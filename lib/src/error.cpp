#include "bnr/error.hpp"

namespace bnr {

const char* to_string(ErrorCode code) noexcept {
    switch (code) {
        case ErrorCode::InvalidArgument: return "invalid argument";
        case ErrorCode::InvalidInput: return "invalid input";
        case ErrorCode::Unsupported: return "unsupported";
        case ErrorCode::DeviceNotFound: return "device not found";
        case ErrorCode::VulkanError: return "Vulkan error";
        case ErrorCode::IoError: return "I/O error";
        case ErrorCode::OutOfMemory: return "out of memory";
    }
    return "unknown error";
}

}  // namespace bnr
