// libFuzzer target: the option parsing and validation of the `bnr` command line.
//
// Input: the arguments after "bnr", one per line ('\n'). bnr::cli::run_command_line runs in
// parse-only mode: each subcommand validates its options as the real one does and returns before
// it reads a file, writes anything or touches the GPU. Expected outcomes: exit code 0, 1 or 2.
// Findings: crashes, sanitizer reports, uncaught exceptions, another exit code, and a file written
// into the working directory (a fresh empty folder; relative output paths land there).
#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <streambuf>
#include <string>
#include <string_view>
#include <vector>

#include "app.hpp"
#include "fuzz_support.hpp"

namespace {

constexpr std::size_t kMaxArgs = 64;

// Discards what the CLI prints (help texts, errors): the terminal output would dominate the run
// time. BNR_FUZZ_VERBOSE=1 keeps it.
class NullBuffer final : public std::streambuf {
protected:
    int overflow(int c) override { return traits_type::not_eof(c); }
    std::streamsize xsputn(const char*, std::streamsize n) override { return n; }
};

std::string g_workdir;

bool workdir_empty() {
    DIR* d = opendir(g_workdir.c_str());
    if (!d) return false;
    bool empty = true;
    while (const dirent* e = readdir(d)) {
        const std::string_view n = e->d_name;
        if (n != "." && n != "..") empty = false;
    }
    closedir(d);
    return empty;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    static NullBuffer null;
    const char* verbose = std::getenv("BNR_FUZZ_VERBOSE");
    if (!verbose || std::string_view(verbose) != "1") {
        std::cout.rdbuf(&null);
        std::cerr.rdbuf(&null);
    }
    // A device is never needed; if the parse-only mode ever let a command through, it finds none.
    setenv("VK_DRIVER_FILES", "/nonexistent/bnr-fuzz-no-driver.json", 1);
    setenv("VK_ICD_FILENAMES", "/nonexistent/bnr-fuzz-no-driver.json", 1);
    const char* t = std::getenv("TMPDIR");
    // $BNR_FUZZ_WORKDIR, else named by the pid alone (one live process has it; a folder left by a
    // crashed one of the same pid is reused, and scripts/fuzz.sh removes those of processes gone).
    // No random suffix: the paths' bytes reach libFuzzer's comparison hooks, and a run with a fixed
    // seed must repeat (scripts/fuzz.sh gives it a fixed folder then).
    const char* given = std::getenv("BNR_FUZZ_WORKDIR");
    g_workdir = given && *given ? std::string(given) : std::string(t && *t ? t : "/tmp") + "/bnr-fuzz-cli-" + bnr::fuzz::padded_pid();
    if (mkdir(g_workdir.c_str(), 0700) != 0 && errno != EEXIST) bnr::fuzz::finding("cannot create " + g_workdir);
    if (chdir(g_workdir.c_str()) != 0) bnr::fuzz::finding("chdir failed");
    std::atexit([] { rmdir(g_workdir.c_str()); });
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    std::vector<std::string> words = {"bnr"};
    for (std::size_t start = 0; start < text.size() && words.size() <= kMaxArgs;) {
        std::size_t nl = text.find('\n', start);
        if (nl == std::string_view::npos) nl = text.size();
        words.emplace_back(text.substr(start, nl - start));
        start = nl + 1;
    }
    std::vector<const char*> argv;
    for (const std::string& w : words) argv.push_back(w.c_str());
    argv.push_back(nullptr);

    const int rc = bnr::cli::run_command_line(static_cast<int>(words.size()), argv.data(), true);
    if (rc != 0 && rc != 1 && rc != 2) bnr::fuzz::finding("exit code " + std::to_string(rc));
    if (!workdir_empty()) bnr::fuzz::finding("parse-only run wrote into the working directory " + g_workdir);
    return 0;
}
