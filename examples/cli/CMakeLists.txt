# The `bnr` command-line tool (docs/cli.md).
find_package(CLI11 CONFIG QUIET)

# Everything but main(): the `bnr` executable and the fuzz target fuzz_cli_options (tests/fuzz).
add_library(bnr_cli_lib OBJECT
  app.cpp
  common.cpp
  cmd_reconstruct.cpp
  cmd_mask.cpp
  cmd_demo.cpp
  cmd_analyze.cpp
)
target_include_directories(bnr_cli_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
if(TARGET CLI11::CLI11)
  target_link_libraries(bnr_cli_lib PUBLIC CLI11::CLI11)
else()
  find_path(BNR_CLI11_INCLUDE_DIR CLI/CLI.hpp REQUIRED)
  target_include_directories(bnr_cli_lib SYSTEM PUBLIC ${BNR_CLI11_INCLUDE_DIR})
endif()
target_link_libraries(bnr_cli_lib PUBLIC bnr bnr_io bnr_synthetic bnr_analysis)
bnr_set_warnings(bnr_cli_lib)

add_executable(bnr_cli main.cpp)
set_target_properties(bnr_cli PROPERTIES OUTPUT_NAME bnr)
target_link_libraries(bnr_cli PRIVATE bnr_cli_lib)
bnr_set_warnings(bnr_cli)
install(TARGETS bnr_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
