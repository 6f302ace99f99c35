# The path tracer example (examples/pathtracer), run as a renderer author would run it: on lavapipe,
# under the Khronos validation layer with synchronization validation (any message fails), and a
# statistical check of its accumulators (convergence across sample counts, seeds, samplers, NEE).
if(NOT TARGET bnr_pathtracer)
  return()
endif()
add_executable(bnr_pathtracer_tests ${CMAKE_CURRENT_LIST_DIR}/test_pathtracer.cpp)
target_link_libraries(bnr_pathtracer_tests PRIVATE bnr bnr_io GTest::gtest_main)
target_compile_definitions(bnr_pathtracer_tests PRIVATE
  BNR_PATHTRACER_EXE="$<TARGET_FILE:bnr_pathtracer>"
  BNR_PATHTRACER_OUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/pathtracer"
  BNR_PATHTRACER_SHADER_CACHE="${CMAKE_BINARY_DIR}/mesa-shader-cache")
add_dependencies(bnr_pathtracer_tests bnr_pathtracer)
if(TARGET bnr_cli)  # the offline check: `bnr reconstruct` on the written EXRs
  target_compile_definitions(bnr_pathtracer_tests PRIVATE BNR_CLI_EXE="$<TARGET_FILE:bnr_cli>")
  add_dependencies(bnr_pathtracer_tests bnr_cli)
endif()
bnr_set_warnings(bnr_pathtracer_tests)
# gtest_discover_tests splits a list-valued property (only its first item would be kept as the
# environment), so the test gets the driver here and passes the shader cache folder to the child.
gtest_discover_tests(bnr_pathtracer_tests
  PROPERTIES LABELS pathtracer TIMEOUT 300
             ENVIRONMENT "${BNR_TEST_DRIVER}"
  DISCOVERY_TIMEOUT 60)
