// bnr: the command-line tool. Subcommands: reconstruct, mask, demo, analyze (docs/cli.md).
// Exit codes: 0 success, 1 an error (bnr::Error: unreadable file, missing channel, bad pixel data,
// device failure), 2 a usage error (unknown option, bad option value, output equal to an input).
#include <exception>
#include <iostream>

#include <CLI/CLI.hpp>

#include "bnr/error.hpp"
#include "common.hpp"

int main(int argc, char** argv) {
    CLI::App app{"bnr: reconstructs the Monte Carlo noise of a render as screen-space blue noise "
                 "(Liu & Han 2020). See docs/cli.md."};
    app.name("bnr");
    app.require_subcommand(1);
    app.set_version_flag("--version", "bnr 0.1.0");
    bnr::cli::add_reconstruct(app);
    bnr::cli::add_mask(app);
    bnr::cli::add_demo(app);
    bnr::cli::add_analyze(app);
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::cerr << "bnr: error: " << e.what() << "\nRun 'bnr --help' or 'bnr SUBCOMMAND --help' for the options.\n";
        return 2;
    } catch (const bnr::cli::UsageError& e) {
        std::cerr << "bnr: error: " << e.what() << "\n";
        return 2;
    } catch (const bnr::Error& e) {
        std::cerr << "bnr: error: " << e.what() << "\n";
        return 1;
    } catch (const std::bad_alloc&) {
        std::cerr << "bnr: error: out of memory\n";
        return 1;
    } catch (const std::exception& e) {
        std::cerr << "bnr: error: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
