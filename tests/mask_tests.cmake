# The blue-noise mask: generator, built-in mask, from_image/to_image (CPU only).
add_executable(bnr_mask_tests ${CMAKE_CURRENT_LIST_DIR}/test_mask.cpp)
target_link_libraries(bnr_mask_tests PRIVATE bnr GTest::gtest_main)
bnr_set_warnings(bnr_mask_tests)
gtest_discover_tests(bnr_mask_tests)
