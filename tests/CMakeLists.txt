find_package(GTest REQUIRED)
include(GoogleTest)

# Each part of the suite lives in its own file.
include(${CMAKE_CURRENT_SOURCE_DIR}/mask_tests.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/analysis_tests.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/io_tests.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/cli_tests.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/gpu_tests.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/package_tests.cmake OPTIONAL)
