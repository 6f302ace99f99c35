# The Python module's tests (python/tests, pytest) on the in-tree build (<build>/python/bnr), on
# lavapipe with the validation layer, comparing with the CLI (BNR_CLI). They need numpy and pytest
# for the interpreter the module is built for (Debian: python3-numpy, python3-pytest). The same
# tests also run on a pip-installed copy in a fresh venv (scripts/test.sh).
# A sanitizer build (cmake/BnrSanitizers.cmake): the interpreter is not built with AddressSanitizer
# but the module is, so the ASan runtime is preloaded (with libstdc++, which ASan's exception
# interceptor must find at start, and scripts/test-sanitizers.sh's keep_vulkan_loaded.so); CPython and numpy keep memory until exit by design, so leak checking is
# off for these tests (the C++ tests check bnr's leaks).
set(BNR_PYTHON_TEST_ENVIRONMENT "")
if(BNR_BUILD_PYTHON AND BNR_SANITIZE MATCHES "address" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so OUTPUT_VARIABLE bnr_libasan
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  set(BNR_PYTHON_TEST_ENVIRONMENT
      "LD_PRELOAD=set:${bnr_libasan}:libstdc++.so.6:${CMAKE_BINARY_DIR}/keep_vulkan_loaded.so;ASAN_OPTIONS=set:verify_asan_link_order=0:detect_leaks=0:halt_on_error=1:abort_on_error=1")
endif()

if(BNR_BUILD_PYTHON)
  add_test(NAME python.pytest
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/python/tests)
  set_tests_properties(python.pytest PROPERTIES
    ENVIRONMENT "${BNR_TEST_DRIVER};MESA_SHADER_CACHE_DIR=${BNR_TEST_SHADER_CACHE};PYTHONPATH=${CMAKE_BINARY_DIR}/python;BNR_CLI=$<TARGET_FILE:bnr_cli>"
    TIMEOUT 900)
endif()

# The examples (docs/python.md): the numpy one everywhere; the Mitsuba one where Mitsuba 3 is
# installed for that interpreter (it says it is skipped otherwise), checked against the CLI.
if(BNR_BUILD_PYTHON)
  add_test(NAME python.example_numpy_frame
           COMMAND ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}/examples/python/numpy_frame.py --size 96
                   --out ${CMAKE_CURRENT_BINARY_DIR}/python-examples/numpy-frame)
  add_test(NAME python.example_mitsuba_stock
           COMMAND ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}/examples/python/mitsuba_stock.py --size 64 --ref-spp 256
                   --out ${CMAKE_CURRENT_BINARY_DIR}/python-examples/mitsuba-stock --cli $<TARGET_FILE:bnr_cli>)
  set_tests_properties(python.example_numpy_frame python.example_mitsuba_stock PROPERTIES
    ENVIRONMENT "${BNR_TEST_DRIVER};MESA_SHADER_CACHE_DIR=${BNR_TEST_SHADER_CACHE};PYTHONPATH=${CMAKE_BINARY_DIR}/python"
    TIMEOUT 600)
  set_tests_properties(python.example_numpy_frame PROPERTIES PASS_REGULAR_EXPRESSION "pMSE ratio 0\\.[0-7]")
  set_tests_properties(python.example_mitsuba_stock PROPERTIES
    PASS_REGULAR_EXPRESSION "the same image, bit for bit|Mitsuba 3 is not installed")
endif()
if(BNR_PYTHON_TEST_ENVIRONMENT)
  set_tests_properties(python.pytest python.example_numpy_frame python.example_mitsuba_stock PROPERTIES
    ENVIRONMENT_MODIFICATION "${BNR_PYTHON_TEST_ENVIRONMENT}")
endif()
