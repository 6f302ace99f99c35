# bnr_io: EXR reading and writing, channel layouts (generic, Mitsuba 3, overrides), PNG previews.
# CPU only.
add_executable(bnr_io_tests ${CMAKE_CURRENT_LIST_DIR}/test_io.cpp)
target_link_libraries(bnr_io_tests PRIVATE bnr_io OpenEXR::OpenEXR GTest::gtest_main)
bnr_set_warnings(bnr_io_tests)
# CliFixture.* is a helper run by tests/cli_tests.cmake, not a test of its own.
gtest_discover_tests(bnr_io_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-CliFixture.*" PROPERTIES LABELS "io;cpu" TIMEOUT 120)

# bnr/io/frame.hpp: a frame read from EXR files with the CLI's rules. CPU only.
add_executable(bnr_frame_tests ${CMAKE_CURRENT_LIST_DIR}/test_frame.cpp)
target_link_libraries(bnr_frame_tests PRIVATE bnr_io GTest::gtest_main)
bnr_set_warnings(bnr_frame_tests)
gtest_discover_tests(bnr_frame_tests DISCOVERY_TIMEOUT 60 TEST_PREFIX "frame." PROPERTIES LABELS "io;cpu" TIMEOUT 120)

# The EXR reader on every kind of file OpenEXR writes, and on headers that claim more than the file
# holds (docs/reliability.md). CPU only.
add_executable(bnr_exr_format_tests ${CMAKE_CURRENT_LIST_DIR}/test_exr_formats.cpp)
target_link_libraries(bnr_exr_format_tests PRIVATE bnr_io OpenEXR::OpenEXR GTest::gtest_main)
bnr_set_warnings(bnr_exr_format_tests)
gtest_discover_tests(bnr_exr_format_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "io;cpu" TIMEOUT 120)
