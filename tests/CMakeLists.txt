find_package(GTest REQUIRED)
include(GoogleTest)

# Every test that touches Vulkan runs on lavapipe, with a shader cache of its own.
set(BNR_TEST_ENVIRONMENT
  VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json
  MESA_SHADER_CACHE_DIR=${CMAKE_BINARY_DIR}/mesa-shader-cache)
# gtest_discover_tests splits list-valued PROPERTIES, so discovered tests get the driver only and
# set their shader cache themselves (tests/support/gpu_test.hpp, BNR_TEST_SHADER_CACHE).
set(BNR_TEST_DRIVER VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json)
set(BNR_TEST_SHADER_CACHE ${CMAKE_BINARY_DIR}/mesa-shader-cache)

# Each part of the suite lives in its own file.
include(${CMAKE_CURRENT_SOURCE_DIR}/mask_tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/analysis_tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/io_tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/cli_tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/stock_quality_tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/gpu_tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/package_tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/pathtracer_tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/viewer_tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/python_tests.cmake)
add_subdirectory(bench)
