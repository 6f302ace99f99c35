# GPU tests: lavapipe, validation layer with synchronization validation; a validation message fails.
add_executable(bnr_gpu_tests
  ${CMAKE_CURRENT_LIST_DIR}/test_gpu_vs_reference.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_kernel.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_bad_input.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_bad_pixels.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_emission.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_emission_balance.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_marginal.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_fireflies.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_host_mean.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_channel_noise.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_statistics.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_risk.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_tile_gating.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_noise_balance.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_fallback.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_energy_limit.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_local_variance.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_noise_match.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_pass_timing.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_host_outputs.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_level_reuse.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_host_transfer.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_threads.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_device_memory.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_device_wait.cpp)
# The marginal test calls the shared math header (shaders/bnr_math.h) directly.
target_include_directories(bnr_gpu_tests PRIVATE ${CMAKE_CURRENT_LIST_DIR} ${PROJECT_SOURCE_DIR}/shaders)
target_compile_definitions(bnr_gpu_tests PRIVATE BNR_TEST_SHADER_CACHE="${BNR_TEST_SHADER_CACHE}")
target_link_libraries(bnr_gpu_tests PRIVATE bnr bnr_synthetic bnr_analysis glm::glm GTest::gtest_main)
bnr_set_warnings(bnr_gpu_tests)
gtest_discover_tests(bnr_gpu_tests PROPERTIES ENVIRONMENT "${BNR_TEST_DRIVER}" DISCOVERY_TIMEOUT 60)

# The embedding test is its own process: it owns its instance and device like a real host.
add_executable(bnr_embedding_tests ${CMAKE_CURRENT_LIST_DIR}/test_embedding.cpp ${CMAKE_CURRENT_LIST_DIR}/test_device_faults.cpp)
target_link_libraries(bnr_embedding_tests PRIVATE bnr bnr_synthetic GTest::gtest_main)
target_include_directories(bnr_embedding_tests PRIVATE ${CMAKE_CURRENT_LIST_DIR})
target_compile_definitions(bnr_embedding_tests PRIVATE BNR_TEST_SHADER_CACHE="${BNR_TEST_SHADER_CACHE}")
bnr_set_warnings(bnr_embedding_tests)
gtest_discover_tests(bnr_embedding_tests PROPERTIES ENVIRONMENT "${BNR_TEST_DRIVER}" DISCOVERY_TIMEOUT 60)
