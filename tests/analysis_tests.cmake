# Tests of bnr::analysis (metrics, spectra, FFT). Included from tests/CMakeLists.txt after
# find_package(GTest) and include(GoogleTest).
add_executable(bnr_analysis_tests ${CMAKE_CURRENT_SOURCE_DIR}/test_analysis.cpp)
target_link_libraries(bnr_analysis_tests PRIVATE bnr::analysis GTest::gtest_main)
bnr_set_warnings(bnr_analysis_tests)
gtest_discover_tests(bnr_analysis_tests DISCOVERY_TIMEOUT 60)
