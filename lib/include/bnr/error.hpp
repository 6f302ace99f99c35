#pragma once
// bnr reports every failure through one channel: a thrown bnr::Error carrying a code and a message
// that names the problem (which input, which channel, which value). Nothing in bnr returns a silent
// error code or prints instead of throwing.
#include <stdexcept>
#include <string>

namespace bnr {

enum class ErrorCode {
    InvalidArgument,  // a setting or description field is out of range or inconsistent
    InvalidInput,     // image data or sizes are wrong (mismatched sizes, missing channels, ...)
    Unsupported,      // the device or format cannot do what was asked
    DeviceNotFound,   // no Vulkan device matched the request
    VulkanError,      // a Vulkan call failed
    IoError,          // a file could not be read or written
    OutOfMemory,      // the device (or the host) could not hold what was asked for; the message says how much
};

const char* to_string(ErrorCode code) noexcept;

class Error : public std::runtime_error {
public:
    Error(ErrorCode code, const std::string& message)
        : std::runtime_error(message), code_(code) {}
    ErrorCode code() const noexcept { return code_; }

private:
    ErrorCode code_;
};

}  // namespace bnr
