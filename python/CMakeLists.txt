# The bnr Python module (bnr._bnr + the bnr package in python/bnr). Two ways in:
#  - in-tree: the root project with BNR_BUILD_PYTHON (on where pybind11 and Python's headers are
#    found) builds it into <build>/python/bnr, and the tests run it from there with pytest;
#  - pip install ./python (scikit-build-core, pyproject.toml): this folder is the top level, it
#    builds the library from the parent folder and installs the package.
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.25)
  project(bnr_python LANGUAGES C CXX)
  set(BNR_BUILD_TESTS OFF CACHE BOOL "" FORCE)
  set(BNR_BUILD_EXAMPLES OFF CACHE BOOL "" FORCE)
  set(BNR_BUILD_VIEWER OFF CACHE BOOL "" FORCE)
  set(BNR_BUILD_PYTHON OFF CACHE BOOL "" FORCE)  # this folder builds the module itself
  set(BNR_BUILD_IO ON CACHE BOOL "" FORCE)
  set(BNR_WARNINGS_AS_ERRORS OFF CACHE BOOL "" FORCE)  # a user's compiler may warn where CI's does not
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/.. bnr EXCLUDE_FROM_ALL)
  set(bnr_python_in_tree OFF)
else()
  set(bnr_python_in_tree ON)
endif()

set(PYBIND11_FINDPYTHON ON)
find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 CONFIG REQUIRED)

pybind11_add_module(bnr_python_module MODULE
  ${CMAKE_CURRENT_SOURCE_DIR}/src/module.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/settings_binding.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/reconstruction_binding.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/io_binding.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/analysis_binding.cpp)
set_target_properties(bnr_python_module PROPERTIES OUTPUT_NAME _bnr)
target_link_libraries(bnr_python_module PRIVATE bnr bnr_io bnr_analysis)
if(COMMAND bnr_set_warnings)
  bnr_set_warnings(bnr_python_module)
endif()

set(bnr_python_sources __init__.py __init__.pyi py.typed)
if(bnr_python_in_tree)
  # <build>/python/bnr: the package as pip would install it, for the tests.
  set(bnr_python_package ${CMAKE_BINARY_DIR}/python/bnr)
  set_target_properties(bnr_python_module PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${bnr_python_package})
  foreach(f IN LISTS bnr_python_sources)
    configure_file(${CMAKE_CURRENT_SOURCE_DIR}/bnr/${f} ${bnr_python_package}/${f} COPYONLY)
  endforeach()
else()
  install(TARGETS bnr_python_module LIBRARY DESTINATION bnr COMPONENT python)
endif()
