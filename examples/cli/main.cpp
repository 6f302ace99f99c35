// bnr: the command-line tool. Subcommands: reconstruct, mask, demo, analyze (docs/cli.md); the
// exit codes are those of bnr::cli::run_command_line (app.hpp).
#include "app.hpp"

int main(int argc, char** argv) { return bnr::cli::run_command_line(argc, argv); }
