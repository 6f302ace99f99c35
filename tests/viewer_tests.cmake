# The interactive viewer (viewer/), run the way the docs' screenshots are made: its automation mode
# under Xvfb on lavapipe with the validation layer (synchronization validation on; any message fails),
# plus bad input that must fail fast with a message and no window.
if(NOT TARGET bnr_viewer)
  return()
endif()
add_executable(viewer_test_tool ${CMAKE_CURRENT_LIST_DIR}/viewer_test_tool.cpp)
find_path(BNR_VIEWER_STB_DIR stb_image.h PATH_SUFFIXES stb REQUIRED)
target_include_directories(viewer_test_tool SYSTEM PRIVATE ${BNR_VIEWER_STB_DIR})
target_link_libraries(viewer_test_tool PRIVATE bnr_io)
bnr_set_warnings(viewer_test_tool)

find_program(BNR_XVFB_RUN xvfb-run)
if(BNR_XVFB_RUN)
  add_test(NAME viewer.screenshot
    COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/viewer_screenshot_test.sh $<TARGET_FILE:bnr_viewer> $<TARGET_FILE:viewer_test_tool>
            $<TARGET_FILE:bnr_pathtracer> ${CMAKE_CURRENT_BINARY_DIR}/viewer)
  set_tests_properties(viewer.screenshot PROPERTIES LABELS viewer TIMEOUT 180 ENVIRONMENT "${BNR_TEST_ENVIRONMENT}"
                                                    RUN_SERIAL TRUE)
else()
  message(STATUS "xvfb-run not found: the viewer's screenshot test is not run (scripts/install-deps.sh installs xvfb)")
endif()

# Bad input: a clear message, exit code 1, no crash; all of it is found before a window opens.
set(BNR_VIEWER_BAD ${CMAKE_CURRENT_BINARY_DIR}/viewer_bad)
file(MAKE_DIRECTORY ${BNR_VIEWER_BAD})
function(bnr_viewer_bad_input name regex)
  string(REPLACE ";" "|" args "${ARGN}")  # a list cannot pass through -D intact
  add_test(NAME viewer.bad_input.${name}
    COMMAND ${CMAKE_COMMAND} "-DEXE=$<TARGET_FILE:bnr_viewer>" "-DARGS=${args}" -DRC=1 "-DREGEX=${regex}"
            -P ${CMAKE_CURRENT_LIST_DIR}/viewer_check_run.cmake)
  set_tests_properties(viewer.bad_input.${name} PROPERTIES LABELS viewer ENVIRONMENT "${BNR_TEST_ENVIRONMENT}")
endfunction()
bnr_viewer_bad_input(unknown_scene "bnr_viewer: error: unknown scene 'nosuchscene' \\(scenes: cornell" --scene nosuchscene)
bnr_viewer_bad_input(missing_exr "bnr_viewer: error: [^\n]*missing\\.exr: no such file" --input ${BNR_VIEWER_BAD}/missing.exr --spp 4)
bnr_viewer_bad_input(empty_sequence "no file matches the sequence pattern" --input "${BNR_VIEWER_BAD}/frame_####.exr" --spp 4)
bnr_viewer_bad_input(missing_reference "nothere\\.exr: no such file" --reference ${BNR_VIEWER_BAD}/nothere.exr)
bnr_viewer_bad_input(bad_option "unknown option '--sigma'" --sigma 3)
bnr_viewer_bad_input(bad_number "--sigma0: expected a number" --sigma0 abc)
bnr_viewer_bad_input(bad_marginal "--marginal: uniform, power or lognormal, got 'gauss'" --marginal gauss)
bnr_viewer_bad_input(bad_firefly_ratio "firefly_ratio must be 0 \\(off\\) or in \\[1, 1e6\\]" --firefly-ratio 0.5)
bnr_viewer_bad_input(bad_view "unknown view 'foo'" --view split:mc,foo)
add_test(NAME viewer.bad_input.setup COMMAND viewer_test_tool write-exr-without-m2 ${BNR_VIEWER_BAD}/no_m2.exr)
set_tests_properties(viewer.bad_input.setup PROPERTIES LABELS viewer FIXTURES_SETUP viewer_bad_exr)
bnr_viewer_bad_input(wrong_channels "no_m2\\.exr.*m2" --input ${BNR_VIEWER_BAD}/no_m2.exr --spp 4)
set_tests_properties(viewer.bad_input.wrong_channels PROPERTIES FIXTURES_REQUIRED viewer_bad_exr)
bnr_viewer_bad_input(bad_device_timeout "--device-timeout: expected a number in \\[0[.0]*, 86400[.0]*\\], got .-1." --device-timeout -1)
# Pixel values are read with each frame, after the window opens: under Xvfb.
if(BNR_XVFB_RUN)
  # A device that never finishes, as a timeout of 0 makes every unfinished wait look: a message and
  # exit code 1 at the first wait, never a hang (the test's TIMEOUT fails one).
  add_test(NAME viewer.hung_device_exits
    COMMAND ${CMAKE_COMMAND} "-DEXE=${BNR_XVFB_RUN}"
            "-DARGS=-a|$<TARGET_FILE:bnr_viewer>|--size|256|--device-timeout|0|--screenshot|${BNR_VIEWER_BAD}/hung.png"
            -DRC=1
            "-DREGEX=bnr_viewer: error: the device did not finish [^\n]* within 0 s: it looks hung \\(--device-timeout\\); exiting at once"
            -P ${CMAKE_CURRENT_LIST_DIR}/viewer_check_run.cmake)
  # xvfb-run -a picks a free display number racily: two at once may pick the same one and fail.
  set_tests_properties(viewer.hung_device_exits PROPERTIES LABELS viewer ENVIRONMENT "${BNR_TEST_ENVIRONMENT}" TIMEOUT 60
                                                           RESOURCE_LOCK xvfb)
  add_test(NAME viewer.bad_input.setup_nan COMMAND viewer_test_tool write-exr-with-nan ${BNR_VIEWER_BAD}/nan.exr)
  set_tests_properties(viewer.bad_input.setup_nan PROPERTIES LABELS viewer FIXTURES_SETUP viewer_nan_exr)
  add_test(NAME viewer.bad_input.nonfinite
    COMMAND ${CMAKE_COMMAND} "-DEXE=${BNR_XVFB_RUN}"
            "-DARGS=-a|$<TARGET_FILE:bnr_viewer>|--input|${BNR_VIEWER_BAD}/nan.exr|--spp|4|--screenshot|${BNR_VIEWER_BAD}/nan.png"
            -DRC=1
            "-DREGEX=nan\\.exr, channel G at pixel \\(x=3, y=2\\) = nan\\); fix the render \\(the viewer does not repair them"
            -P ${CMAKE_CURRENT_LIST_DIR}/viewer_check_run.cmake)
  set_tests_properties(viewer.bad_input.nonfinite PROPERTIES LABELS viewer ENVIRONMENT "${BNR_TEST_ENVIRONMENT}"
                                                           FIXTURES_REQUIRED viewer_nan_exr TIMEOUT 120 RESOURCE_LOCK xvfb)
endif()
