# libFuzzer targets (BNR_FUZZ=ON, clang): scripts/fuzz.sh builds them and runs them over their seeds
# (tests/fuzz/corpus) and the saved findings (tests/fuzz/regressions). Every target of the build is
# compiled with -fsanitize=fuzzer-no-link (cmake/BnrSanitizers.cmake); the fuzz targets link
# libFuzzer and its main() with -fsanitize=fuzzer.
if(NOT TARGET bnr_io)
  message(FATAL_ERROR "BNR_FUZZ needs bnr_io: configure with BNR_BUILD_EXAMPLES, BNR_BUILD_TESTS or BNR_BUILD_IO on")
endif()

function(bnr_add_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE ${ARGN})
  bnr_set_warnings(${name})
endfunction()

bnr_add_fuzzer(fuzz_exr_reader bnr_io)
bnr_add_fuzzer(fuzz_channel_layout bnr_io)
# The mask loader of `bnr reconstruct --mask` and the option parsing live in the CLI's sources.
if(TARGET bnr_cli_lib)
  bnr_add_fuzzer(fuzz_mask_loader bnr_cli_lib)
  bnr_add_fuzzer(fuzz_cli_options bnr_cli_lib)
endif()

# Writes the seed corpus (scripts/fuzz.sh --seeds). Not a fuzzer; -fsanitize=fuzzer-no-link at
# link time brings the coverage callbacks the instrumented code calls.
add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_options(fuzz_make_seeds PRIVATE -fsanitize=fuzzer-no-link)
target_link_libraries(fuzz_make_seeds PRIVATE OpenEXR::OpenEXR)
bnr_set_warnings(fuzz_make_seeds)
