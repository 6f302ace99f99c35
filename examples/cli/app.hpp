#pragma once
// The `bnr` command line as a function, shared by main.cpp and the fuzz target
// tests/fuzz/fuzz_cli_options.cpp.
namespace bnr::cli {

// Parses the command line and runs its subcommand. Returns the exit code: 0 success, 1 an error
// (bnr::Error: unreadable file, missing channel, bad pixel data, device failure), 2 a usage error
// (unknown option, bad option value, output equal to an input).
// parse_only: each subcommand validates its options exactly as it would (ranges, settings, output
// paths) and then returns, before it reads a file, writes anything or touches the GPU.
int run_command_line(int argc, const char* const* argv, bool parse_only = false);

}  // namespace bnr::cli
