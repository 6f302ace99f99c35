#include "app.hpp"

#include <exception>
#include <iostream>
#include <new>

#include <CLI/CLI.hpp>

#include "bnr/error.hpp"
#include "common.hpp"

namespace bnr::cli {

int run_command_line(int argc, const char* const* argv, bool parse_only) {
    CLI::App app{"bnr: reconstructs the Monte Carlo noise of a render as screen-space blue noise "
                 "(Liu & Han 2020). See docs/cli.md."};
    app.name("bnr");
    app.require_subcommand(1);
    app.set_version_flag("--version", "bnr 0.1.0");
    add_reconstruct(app, parse_only);
    add_mask(app, parse_only);
    add_demo(app, parse_only);
    add_analyze(app, parse_only);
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
    } catch (const UsageError& e) {
        std::cerr << "bnr: error: " << e.what() << "\n";
        return 2;
    } catch (const Error& e) {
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

}  // namespace bnr::cli
