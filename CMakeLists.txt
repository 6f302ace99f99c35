cmake_minimum_required(VERSION 3.25)
project(bnr VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(BNR_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" ON)
option(BNR_BUILD_TESTS "Build the test suite" ON)
option(BNR_BUILD_EXAMPLES "Build the CLI and examples" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(BnrWarnings)

find_package(Vulkan REQUIRED)
find_package(glm REQUIRED)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

add_subdirectory(lib)

if(BNR_BUILD_EXAMPLES OR BNR_BUILD_TESTS)
  find_package(OpenEXR CONFIG REQUIRED)
  add_subdirectory(lib/io)
  add_subdirectory(lib/analysis)
endif()

if(BNR_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

# The interactive viewer (viewer/, docs/viewer.md): needs GLFW 3 and Dear ImGui (Debian's libimgui-dev,
# found by pkg-config) and the path tracer from the examples.
find_package(glfw3 3.3 QUIET)
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(IMGUI QUIET IMPORTED_TARGET imgui)
endif()
set(_bnr_viewer_default OFF)
if(glfw3_FOUND AND IMGUI_FOUND AND BNR_BUILD_EXAMPLES)
  set(_bnr_viewer_default ON)
endif()
option(BNR_BUILD_VIEWER "Build the interactive viewer (GLFW + Dear ImGui)" ${_bnr_viewer_default})
if(BNR_BUILD_VIEWER)
  if(NOT glfw3_FOUND OR NOT IMGUI_FOUND OR NOT BNR_BUILD_EXAMPLES)
    message(FATAL_ERROR "BNR_BUILD_VIEWER needs glfw3, imgui (pkg-config) and BNR_BUILD_EXAMPLES=ON")
  endif()
  add_subdirectory(viewer)
endif()

if(BNR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
