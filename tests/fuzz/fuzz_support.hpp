#pragma once
// Helpers shared by the fuzz targets of tests/fuzz (scripts/fuzz.sh).
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "bnr/io/exr.hpp"

namespace bnr::fuzz {

// A finding that is no crash by itself (a broken invariant): libFuzzer saves the input on abort().
[[noreturn]] inline void finding(const std::string& what) {
    std::fprintf(stderr, "bnr fuzz finding: %s\n", what.c_str());
    std::fflush(stderr);
    std::abort();
}

// The process id in ten digits. Paths land in messages that the targets scan character by
// character, so a path whose length followed the pid's would change the coverage, and a run with
// a fixed seed would not repeat (scripts/fuzz.sh).
inline std::string padded_pid() {
    std::string digits = std::to_string(getpid());
    return std::string(digits.size() < 10 ? 10 - digits.size() : 0, '0') + digits;
}

// The readers take a path: the input is written to one file per process, in /dev/shm when it
// exists (no disk traffic), else in $TMPDIR or /tmp; removed at exit.
class TempFile {
public:
    explicit TempFile(const std::string& tag) {
        std::string dir = "/dev/shm";
        if (access(dir.c_str(), W_OK) != 0) {
            const char* t = std::getenv("TMPDIR");
            dir = t && *t ? t : "/tmp";
        }
        path_ = dir + "/bnr-fuzz-" + tag + "-" + padded_pid() + ".exr";
    }
    ~TempFile() { std::remove(path_.c_str()); }
    TempFile(const TempFile&) = delete;
    TempFile& operator=(const TempFile&) = delete;

    const std::string& write(const std::uint8_t* data, std::size_t size) {
        std::FILE* f = std::fopen(path_.c_str(), "wb");
        if (!f) finding("cannot write the temporary file " + path_);
        if (size > 0 && std::fwrite(data, 1, size, f) != size) finding("short write to " + path_);
        if (std::fclose(f) != 0) finding("cannot close " + path_);
        return path_;
    }

private:
    std::string path_;
};

// True if every line of `text` is unchanged by io::printable: what the tools print never carries
// a control character or malformed UTF-8 taken from a file.
inline bool printable_lines(std::string_view text) {
    std::size_t start = 0;
    for (;;) {
        const std::size_t nl = text.find('\n', start);
        const std::string_view line = text.substr(start, nl == std::string_view::npos ? std::string_view::npos : nl - start);
        if (io::printable(line) != line) return false;
        if (nl == std::string_view::npos) return true;
        start = nl + 1;
    }
}

}  // namespace bnr::fuzz
