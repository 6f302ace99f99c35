# Sanitizer and fuzzing builds (docs/reliability.md).
#
# BNR_SANITIZE: a comma-separated list handed to -fsanitize for every target of the build (the
# library, the CLI, the tests, the viewer and the Python module):
#   address,undefined   AddressSanitizer + UndefinedBehaviorSanitizer (LeakSanitizer comes with
#                       AddressSanitizer on Linux); scripts/test-sanitizers.sh
#   thread              ThreadSanitizer (the viewer's worker thread, the thread tests)
# UndefinedBehaviorSanitizer is made fatal (-fno-sanitize-recover) so that a report fails its test.
#
# BNR_FUZZ (clang only): instruments every target for libFuzzer (-fsanitize=fuzzer-no-link) and builds
# the fuzz targets of tests/fuzz; scripts/fuzz.sh.
set(BNR_SANITIZE "" CACHE STRING "Sanitizers for every target: address,undefined | thread | empty for none")
option(BNR_FUZZ "Build the libFuzzer targets in tests/fuzz (clang only)" OFF)

if(BNR_SANITIZE)
  if(BNR_SANITIZE MATCHES "thread" AND BNR_SANITIZE MATCHES "address")
    message(FATAL_ERROR "BNR_SANITIZE: thread and address cannot be combined (got '${BNR_SANITIZE}')")
  endif()
  add_compile_options(-fsanitize=${BNR_SANITIZE} -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${BNR_SANITIZE})
  if(BNR_SANITIZE MATCHES "undefined")
    add_compile_options(-fno-sanitize-recover=undefined)
  endif()
  # GCC's -Wmaybe-uninitialized and -Wnull-dereference give false positives under the sanitizers'
  # instrumentation (GCC documents that -fsanitize changes its warnings); they stay on elsewhere.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
endif()

if(BNR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "BNR_FUZZ needs clang (libFuzzer); configure with -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
  # Clang links the coverage callbacks' runtime only with the flag at link time too: without it
  # (and without BNR_SANITIZE, whose runtimes bring them) every executable fails to link.
  add_link_options(-fsanitize=fuzzer-no-link)
endif()
