cmake_minimum_required(VERSION 3.25)
project(bnr VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(BNR_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" ON)
option(BNR_BUILD_TESTS "Build the test suite" ON)
option(BNR_BUILD_EXAMPLES "Build the CLI and examples" ON)
option(BNR_BUILD_IO "Build bnr_io and bnr_analysis (EXR files, metrics) without the examples or tests" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(BnrWarnings)
include(BnrSanitizers)

find_package(Vulkan REQUIRED)
find_package(glm REQUIRED)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

add_subdirectory(lib)

if(BNR_BUILD_EXAMPLES OR BNR_BUILD_TESTS OR BNR_BUILD_IO)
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

# The Python module (python/, docs/python.md): needs pybind11 and Python's headers (Debian's
# pybind11-dev, python3-dev); its tests need numpy and pytest.
set(_bnr_python_default OFF)
if(PROJECT_IS_TOP_LEVEL AND (BNR_BUILD_EXAMPLES OR BNR_BUILD_TESTS))
  set(PYBIND11_FINDPYTHON ON)
  find_package(Python QUIET COMPONENTS Interpreter Development.Module)
  if(Python_FOUND)
    find_package(pybind11 2.10 CONFIG QUIET)
  endif()
  if(Python_FOUND AND pybind11_FOUND)
    set(_bnr_python_default ON)
  endif()
endif()
option(BNR_BUILD_PYTHON "Build the Python module (pybind11)" ${_bnr_python_default})
if(BNR_BUILD_PYTHON)
  add_subdirectory(python)
endif()

if(BNR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(BNR_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
