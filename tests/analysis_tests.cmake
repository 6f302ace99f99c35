# Tests of bnr::analysis (metrics, spectra, FFT, image statistics, the emitter region). Included from
# tests/CMakeLists.txt after find_package(GTest) and include(GoogleTest). bnr::io only for
# AnalysisCliFixture.*, which writes the EXR scene of the `bnr analyze` CLI tests (run from
# tests/cli_tests.cmake, not discovered here).
add_executable(bnr_analysis_tests ${CMAKE_CURRENT_SOURCE_DIR}/test_analysis.cpp)
target_link_libraries(bnr_analysis_tests PRIVATE bnr::analysis bnr::io GTest::gtest_main)
bnr_set_warnings(bnr_analysis_tests)
gtest_discover_tests(bnr_analysis_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-AnalysisCliFixture.*")
