# The `bnr` command-line tool, run as a user would run it. The GPU runs use lavapipe.
# Each test checks the exit code and a regular expression on the output (stdout + stderr) through
# a small CMake script, so a crash can never pass as an expected failure.
if(NOT TARGET bnr_cli)
  return()
endif()

set(BNR_CLI_DIR ${CMAKE_CURRENT_BINARY_DIR}/cli)
set(BNR_CLI_DEMO ${BNR_CLI_DIR}/demo)
set(BNR_CLI_CHECK ${CMAKE_CURRENT_BINARY_DIR}/bnr_cli_check.cmake)
file(WRITE ${BNR_CLI_CHECK} [=[
# cmake -DBNR=<bnr> -DARGS=<list> -DRC=<exit code> [-DREGEX=<regex>] [-DNOT_REGEX=<regex>] -P bnr_cli_check.cmake
execute_process(COMMAND ${BNR} ${ARGS} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
set(all "${out}${err}")
string(REPLACE ";" " " shown "${ARGS}")
if(NOT "${rc}" STREQUAL "${RC}")
  message(FATAL_ERROR "bnr ${shown}\nexit code '${rc}', expected ${RC}\n--- output ---\n${all}")
endif()
if(DEFINED REGEX AND NOT all MATCHES "${REGEX}")
  message(FATAL_ERROR "bnr ${shown}\noutput does not match '${REGEX}'\n--- output ---\n${all}")
endif()
if(DEFINED NOT_REGEX AND all MATCHES "${NOT_REGEX}")
  message(FATAL_ERROR "bnr ${shown}\noutput matches '${NOT_REGEX}'\n--- output ---\n${all}")
endif()
message("${all}")
]=])

# bnr_cli_test(NAME RC <code> ARGS <args...> [REGEX <re>] [NOT_REGEX <re>] [SETUP <fixture>] [REQUIRES <fixtures...>])
function(bnr_cli_test name)
  cmake_parse_arguments(T "" "RC;REGEX;NOT_REGEX;SETUP" "ARGS;REQUIRES" ${ARGN})
  string(REPLACE ";" "\\;" args "${T_ARGS}")
  set(defs "-DBNR=$<TARGET_FILE:bnr_cli>" "-DARGS=${args}" "-DRC=${T_RC}")
  if(DEFINED T_REGEX)
    list(APPEND defs "-DREGEX=${T_REGEX}")
  endif()
  if(DEFINED T_NOT_REGEX)
    list(APPEND defs "-DNOT_REGEX=${T_NOT_REGEX}")
  endif()
  add_test(NAME cli.${name} COMMAND ${CMAKE_COMMAND} ${defs} -P ${BNR_CLI_CHECK})
  set_tests_properties(cli.${name} PROPERTIES
    LABELS "cli"
    TIMEOUT 300
    ENVIRONMENT "VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json;BNR_DEVICE=")
  if(DEFINED T_SETUP)
    set_tests_properties(cli.${name} PROPERTIES FIXTURES_SETUP ${T_SETUP})
  endif()
  if(DEFINED T_REQUIRES)
    set_tests_properties(cli.${name} PROPERTIES FIXTURES_REQUIRED "${T_REQUIRES}")
  endif()
endfunction()

# --- fixtures: a fresh folder, the demo's files, derived bad inputs ---
add_test(NAME cli.clean COMMAND ${CMAKE_COMMAND} -E rm -rf ${BNR_CLI_DIR})
set_tests_properties(cli.clean PROPERTIES LABELS "cli" FIXTURES_SETUP cli_clean)

bnr_cli_test(demo RC 0 SETUP cli_demo REQUIRES cli_clean
  ARGS demo --size 64 --spp 4 --out ${BNR_CLI_DEMO}
  REGEX "mse MC.*\n +4 ")

add_test(NAME cli.make_nonfinite COMMAND bnr_io_tests --gtest_filter=CliFixture.WriteNonFiniteCopy)
set_tests_properties(cli.make_nonfinite PROPERTIES
  LABELS "cli" FIXTURES_SETUP cli_nonfinite FIXTURES_REQUIRED cli_demo
  ENVIRONMENT "BNR_NONFINITE_IN=${BNR_CLI_DEMO}/input_4.exr;BNR_NONFINITE_OUT=${BNR_CLI_DIR}/input_nan.exr"
  FAIL_REGULAR_EXPRESSION "SKIPPED|FAILED")

add_test(NAME cli.make_truncated
  COMMAND sh -c "head -c 3000 '${BNR_CLI_DEMO}/input_4.exr' > '${BNR_CLI_DIR}/input_truncated.exr'")
set_tests_properties(cli.make_truncated PROPERTIES LABELS "cli" FIXTURES_SETUP cli_truncated FIXTURES_REQUIRED cli_demo)

# --- the main job ---
bnr_cli_test(reconstruct RC 0 SETUP cli_out REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       -o ${BNR_CLI_DIR}/out.exr --preview ${BNR_CLI_DIR}/out.png --debug-layers
  REGEX "device: .*reconstruction: [0-9.]+ ms.*wrote .*out.png")

# --pass-times: every pass's GPU time, in the order they ran.
bnr_cli_test(reconstruct_pass_times RC 0 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       -o ${BNR_CLI_DIR}/out_pass_times.exr --pass-times
  REGEX "pass times \\(GPU ms\\): upload [0-9.]+. prepare [0-9.]+. level 0 trial [0-9.]+. level 0 risk [0-9.]+. level 0 tiles [0-9.]+. level 0 [0-9.]+..* remap [0-9.]+. noise balance [0-9.]+. fallback [0-9.]+. energy [0-9.]+. download [0-9.]+. total [0-9.]+")

# --fallback-window: the perceptual fallback runs after the noise balance, as one pass (then the
# energy pass: its sums and scale).
bnr_cli_test(reconstruct_fallback RC 0 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       -o ${BNR_CLI_DIR}/out_fallback.exr --pass-times --fallback-window 33
  REGEX "remap [0-9.]+. noise balance [0-9.]+. fallback [0-9.]+. energy [0-9.]+. download [0-9.]+. total [0-9.]+")

# The same inputs through the files give exactly the demo's own output.
bnr_cli_test(reconstruct_matches_demo RC 0 REQUIRES cli_demo cli_out
  ARGS analyze --image ${BNR_CLI_DIR}/out.exr --reference ${BNR_CLI_DEMO}/output_4.exr
  REGEX "\"all\": {\n    \"image\": {\"mse\": 0,")

bnr_cli_test(analyze RC 0 REQUIRES cli_demo cli_out
  ARGS analyze --image ${BNR_CLI_DIR}/out.exr --reference ${BNR_CLI_DEMO}/reference.exr
       --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --json ${BNR_CLI_DIR}/metrics.json
  REGEX "\"all\": {.*\"ratio\": {\"mse\": [0-9.e-]+, \"pmse_s1\": .*\"edge\": .*\"gbuffer_edges\": .*\"radiance_edges\": .*\"flat\": ")

# Several --image (seeds of the same N): averaged metrics and the bias in every region.
bnr_cli_test(analyze_seeds RC 0 REQUIRES cli_demo cli_out
  ARGS analyze --image ${BNR_CLI_DIR}/out.exr --image ${BNR_CLI_DEMO}/output_4.exr --image ${BNR_CLI_DEMO}/input_4.exr
       --reference ${BNR_CLI_DEMO}/reference.exr --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr
  REGEX "\"images\": 3,.*\"all\": {\n    \"image\": {\"mse\": [0-9.e-]+, \"pmse_s1\": [0-9.e-]+, \"pmse_s1_48\": [0-9.e-]+, \"pmse_s2\": [0-9.e-]+, \"lf_010\": [0-9.e-]+, \"lf_025\": [0-9.e-]+, \"hf_lf_db\": [0-9.e-]+.*\"input\": {\"mse\".*\"ratio\": {\"mse\".*\"bias\": {\"pmse_s1\": [0-9.e-]+, \"noise_floor\": [0-9.e-]+, \"relative\": [0-9.e-]+, \"noise_floor_relative\": [0-9.e-]+}.*\"edge\": {.*\"bias\": {.*\"flat\": {.*\"bias\": {")

# One image: no bias; no --spp: no wlf.
bnr_cli_test(analyze_single_no_bias RC 0 REQUIRES cli_demo cli_out
  ARGS analyze --image ${BNR_CLI_DIR}/out.exr --reference ${BNR_CLI_DEMO}/reference.exr --input ${BNR_CLI_DEMO}/input_4.exr
  REGEX "\"ratio\": {\"mse\""
  NOT_REGEX "bias|wlf")

# Whitened LF: a reference with second moments (here the 4-spp input's own m2.R/G/B) and --spp.
bnr_cli_test(analyze_wlf RC 0 REQUIRES cli_demo
  ARGS analyze --image ${BNR_CLI_DEMO}/output_4.exr --reference ${BNR_CLI_DEMO}/input_4.exr --spp 4
  REGEX "\"spp\": 4,.*\"image\": {[^}]*\"wlf\": [0-9.e-]+}")

bnr_cli_test(analyze_wlf_needs_moments RC 0 REQUIRES cli_demo
  ARGS analyze --image ${BNR_CLI_DEMO}/output_4.exr --reference ${BNR_CLI_DEMO}/reference.exr --spp 4
  REGEX "bnr: warning: --spp is given but [^\n]*reference.exr has no second moments"
  NOT_REGEX "\"wlf\"")

# Spectrum CSV and plot, error image; then check what was written.
bnr_cli_test(analyze_outputs RC 0 SETUP cli_analyze_out REQUIRES cli_demo
  ARGS analyze --image ${BNR_CLI_DEMO}/output_4.exr --reference ${BNR_CLI_DEMO}/reference.exr
       --input ${BNR_CLI_DEMO}/input_4.exr --spectrum-csv ${BNR_CLI_DIR}/spectrum.csv
       --spectrum-png ${BNR_CLI_DIR}/spectrum.png --error-exr ${BNR_CLI_DIR}/error.exr --json ${BNR_CLI_DIR}/analyze.json
  REGEX "wrote [^\n]*spectrum.csv\nwrote [^\n]*spectrum.png\nwrote [^\n]*error.exr")
add_test(NAME cli.analyze_outputs_check
  COMMAND sh -c "head -2 '${BNR_CLI_DIR}/spectrum.csv' && wc -l < '${BNR_CLI_DIR}/spectrum.csv' && head -c 8 '${BNR_CLI_DIR}/spectrum.png' | od -An -c && grep -c '\"ratio\"' '${BNR_CLI_DIR}/analyze.json'")
set_tests_properties(cli.analyze_outputs_check PROPERTIES LABELS "cli" FIXTURES_REQUIRED cli_analyze_out
  PASS_REGULAR_EXPRESSION "^f_lo,f_hi,frequency,image,input\n0,0.015625,0.0078125,[^\n]*\n *47\n *211 +P +N +G[^\n]*\n1\n$")
# The error image's Y is the signed error: measured against a zero-error copy of itself it has mse 0.
bnr_cli_test(analyze_error_exr RC 0 REQUIRES cli_analyze_out
  ARGS analyze --image ${BNR_CLI_DIR}/error.exr --reference ${BNR_CLI_DIR}/error.exr
  REGEX "\"image\": {\"mse\": 0,")

# Failures.
bnr_cli_test(analyze_missing_reference RC 2 REQUIRES cli_demo
  ARGS analyze --image ${BNR_CLI_DEMO}/output_4.exr
  REGEX "bnr: error: --reference is required")
bnr_cli_test(analyze_reference_not_found RC 1 REQUIRES cli_demo
  ARGS analyze --image ${BNR_CLI_DEMO}/output_4.exr --reference ${BNR_CLI_DIR}/no_reference.exr
  REGEX "bnr: error: [^\n]*no_reference.exr: no such file")
bnr_cli_test(analyze_size_mismatch RC 1 REQUIRES cli_demo cli_mask
  ARGS analyze --image ${BNR_CLI_DIR}/mask.exr --reference ${BNR_CLI_DEMO}/reference.exr
  REGEX "bnr: error: size mismatch: [^\n]*mask.exr is 32 x 32 but [^\n]*reference.exr is 64 x 64")
bnr_cli_test(analyze_refuses_to_overwrite_input RC 2 REQUIRES cli_demo
  ARGS analyze --image ${BNR_CLI_DEMO}/output_4.exr --reference ${BNR_CLI_DEMO}/reference.exr
       --spectrum-csv ${BNR_CLI_DEMO}/reference.exr
  REGEX "--spectrum-csv [^\n]*reference.exr is the same file as the input --reference")

# The image statistics and the region outside_emitters, on a 16 x 16 scene with known numbers
# (AnalysisCliFixture.WriteEmitterScene in tests/test_analysis.cpp): reference Y = 1, input Y = 1.25,
# the image Y = 3 within 2 px (Chebyshev) of the emitter at (4, 4) (25 px, one of them (3, 3, -1)),
# 1.5 elsewhere except 3 pixels (-0.5, 1.5, 1.5) (Y = 1.0748). Outside: 231 px,
# mse = (228 * 0.25 + 3 * 0.0748^2) / 231, mean Y = (228 * 1.5 + 3 * 1.0748) / 231, 3 / 231 negative.
set(BNR_CLI_EMIT ${BNR_CLI_DIR}/emitters)
add_test(NAME cli.make_analyze_emitters COMMAND bnr_analysis_tests --gtest_filter=AnalysisCliFixture.WriteEmitterScene)
set_tests_properties(cli.make_analyze_emitters PROPERTIES
  LABELS "cli" FIXTURES_SETUP cli_analyze_emitters FIXTURES_REQUIRED cli_clean
  ENVIRONMENT "BNR_ANALYZE_EMITTER_OUT=${BNR_CLI_EMIT}"
  FAIL_REGULAR_EXPRESSION "SKIPPED|FAILED")
bnr_cli_test(analyze_outside_emitters RC 0 REQUIRES cli_analyze_emitters
  ARGS analyze --image ${BNR_CLI_EMIT}/image.exr --reference ${BNR_CLI_EMIT}/reference.exr
       --input ${BNR_CLI_EMIT}/input.exr --gbuffer ${BNR_CLI_EMIT}/gbuffer.exr
  REGEX "\"all\": {\n    \"image\": {\"mse\": 0.6091601[0-9]*, [^}]*\"pixels\": 256, \"mean_luminance\": 1.640373[0-9]*, \"negative_fraction\": 0.015625}.*\"input\": {[^}]*\"mean_luminance\": 1.25, \"negative_fraction\": 0}.*\"energy\": 0.3122987[0-9]*, \"energy_vs_ref_excess\": -?[0-9][0-9.e+-]*}.*\"flat\".*\"outside_emitters\": {\n    \"image\": {\"mse\": 0.2468259[0-9]*, [^}]*\"pixels\": 231, \"mean_luminance\": 1.494477[0-9]*, \"negative_fraction\": 0.01298701[0-9]*}.*\"energy\": 0.1955823[0-9]*, \"energy_vs_ref_excess\": -?[0-9][0-9.e+-]*}")
bnr_cli_test(analyze_outside_emitters_radius RC 0 REQUIRES cli_analyze_emitters
  ARGS analyze --image ${BNR_CLI_EMIT}/image.exr --reference ${BNR_CLI_EMIT}/reference.exr
       --gbuffer ${BNR_CLI_EMIT}/gbuffer.exr --emitter-radius 0
  REGEX "\"outside_emitters\": {\n    \"image\": {[^}]*\"pixels\": 255, ")
# Several images: mean_luminance and negative_fraction are averaged, energy uses the average.
bnr_cli_test(analyze_outside_emitters_seeds RC 0 REQUIRES cli_analyze_emitters
  ARGS analyze --image ${BNR_CLI_EMIT}/image.exr --image ${BNR_CLI_EMIT}/input.exr
       --reference ${BNR_CLI_EMIT}/reference.exr --input ${BNR_CLI_EMIT}/input.exr
  REGEX "\"all\": {\n    \"image\": {[^}]*\"mean_luminance\": 1.445186[0-9]*, \"negative_fraction\": 0.0078125}.*\"energy\": 0.1561493[0-9]*, \"energy_vs_ref_excess\": -?[0-9][0-9.e+-]*}")
bnr_cli_test(analyze_emission_without_normal_depth RC 0 REQUIRES cli_analyze_emitters
  ARGS analyze --image ${BNR_CLI_EMIT}/image.exr --reference ${BNR_CLI_EMIT}/reference.exr
       --gbuffer ${BNR_CLI_EMIT}/gbuffer_emission_only.exr
  REGEX "\"outside_emitters\": {\n    \"image\": {\"mse\": 0.2468259.*warning: [^\n]*no normal and depth channels: no regions 'edge' and 'flat' \\(nor 'gbuffer_edges', 'radiance_edges'\\)"
  NOT_REGEX "\"edge\"|_edges\"")
bnr_cli_test(analyze_gbuffer_without_emission RC 0 REQUIRES cli_analyze_emitters
  ARGS analyze --image ${BNR_CLI_EMIT}/image.exr --reference ${BNR_CLI_EMIT}/reference.exr
       --gbuffer ${BNR_CLI_EMIT}/gbuffer_no_emission.exr
  REGEX "\"flat\": {"
  NOT_REGEX "outside_emitters|warning")
# The three edge regions on a reference with a radiance step (columns 7 | 8) and a G-buffer without an
# edge: gbuffer_edges empty, radiance_edges = columns 4..11 (128 px), flat the other 128; with the
# G-buffer's emission, the 25 px around the emitter are also left out of outside_emitters. --table
# prints the regions as a markdown table instead of the JSON, which --json still writes.
bnr_cli_test(analyze_radiance_edges RC 0 REQUIRES cli_analyze_emitters
  ARGS analyze --image ${BNR_CLI_EMIT}/image.exr --reference ${BNR_CLI_EMIT}/reference_step.exr
       --input ${BNR_CLI_EMIT}/input.exr --gbuffer ${BNR_CLI_EMIT}/gbuffer.exr
  REGEX "\"edge\": {\n    \"image\": {[^}]*\"pixels\": 0,.*\"gbuffer_edges\": {\n    \"image\": {[^}]*\"pixels\": 0,.*\"radiance_edges\": {\n    \"image\": {[^}]*\"pixels\": 128,.*\"input\": {[^}]*\"pixels\": 128,.*\"ratio\": {\"mse\": [0-9.e-]+, \"pmse_s1\": [0-9.e-]+.*\"flat\": {\n    \"image\": {[^}]*\"pixels\": 128,.*\"outside_emitters\": {\n    \"image\": {[^}]*\"pixels\": 231,")
bnr_cli_test(analyze_table RC 0 REQUIRES cli_analyze_emitters
  ARGS analyze --image ${BNR_CLI_EMIT}/image.exr --reference ${BNR_CLI_EMIT}/reference_step.exr
       --input ${BNR_CLI_EMIT}/input.exr --gbuffer ${BNR_CLI_EMIT}/gbuffer_no_emission.exr --table
       --json ${BNR_CLI_EMIT}/table.json
  REGEX "^\\| region \\| pixels \\| mse \\| pmse_s1 \\| mse ratio \\| pmse_s1 ratio \\|\n\\|---\\|---\\|---\\|---\\|---\\|---\\|\n\\| all \\| 256 \\| [^\n]*\n\\| edge \\| 0 \\| null \\| null \\| null \\| null \\|\n\\| gbuffer_edges \\| 0 \\| [^\n]*\n\\| radiance_edges \\| 128 \\| [0-9.e-]+ \\| [0-9.e-]+ \\| [0-9.e-]+ \\| [0-9.e-]+ \\|\n\\| flat \\| 128 \\| [^\n]*\n$"
  NOT_REGEX "\"all\"")
add_test(NAME cli.analyze_table_json
  COMMAND sh -c "grep -c '\"radiance_edges\"' '${BNR_CLI_EMIT}/table.json'")
set_tests_properties(cli.analyze_table_json PROPERTIES LABELS "cli" DEPENDS cli.analyze_table
  FIXTURES_REQUIRED cli_analyze_emitters PASS_REGULAR_EXPRESSION "^1\n$")

bnr_cli_test(analyze_emission_incomplete RC 1 REQUIRES cli_analyze_emitters
  ARGS analyze --image ${BNR_CLI_EMIT}/image.exr --reference ${BNR_CLI_EMIT}/reference.exr
       --gbuffer ${BNR_CLI_EMIT}/gbuffer_emission_r.exr
  REGEX "bnr: error: [^\n]*gbuffer_emission_r.exr: incomplete emission channels: has emission.R [^\n]*needs emission.R, emission.G and emission.B \\(missing emission.G, emission.B\\)")
bnr_cli_test(analyze_gbuffer_without_regions RC 1 REQUIRES cli_analyze_emitters
  ARGS analyze --image ${BNR_CLI_EMIT}/image.exr --reference ${BNR_CLI_EMIT}/reference.exr
       --gbuffer ${BNR_CLI_EMIT}/input.exr
  REGEX "missing channels for roles normal, depth.*or emission.R, emission.G, emission.B for outside_emitters")
bnr_cli_test(analyze_emitter_radius_range RC 2 REQUIRES cli_analyze_emitters
  ARGS analyze --image ${BNR_CLI_EMIT}/image.exr --reference ${BNR_CLI_EMIT}/reference.exr
       --gbuffer ${BNR_CLI_EMIT}/gbuffer.exr --emitter-radius 65
  REGEX "--emitter-radius must be [^\n]*in \\[0, 64\\], got 65")

bnr_cli_test(reconstruct_poster_options RC 0 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       --settings poster --sigma0 16 --channel-mode decorrelated --no-variance-correction --mask-offset 3,-5 --marginal power
       --channels albedo=none -o ${BNR_CLI_DIR}/out_poster.exr --quiet
  NOT_REGEX "device:")

bnr_cli_test(mask RC 0 SETUP cli_mask REQUIRES cli_clean cli_demo  # the demo creates the folder
  ARGS mask -o ${BNR_CLI_DIR}/mask.exr --size 32 --channels 4 --seed 7
  REGEX "wrote .*mask.exr")

bnr_cli_test(reconstruct_user_mask RC 0 REQUIRES cli_demo cli_mask
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       --mask ${BNR_CLI_DIR}/mask.exr -o ${BNR_CLI_DIR}/out_mask.exr
  REGEX "wrote ")

# --- failures: a clear message, the right exit code ---
bnr_cli_test(missing_file RC 1 REQUIRES cli_clean cli_demo  # the demo creates the output folder
  ARGS reconstruct --input ${BNR_CLI_DIR}/does_not_exist.exr --spp 4 -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: [^\n]*does_not_exist.exr: no such file")

bnr_cli_test(missing_channel RC 1 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --spp 4 -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: [^\n]*input_4.exr: missing channels for roles normal, depth\n  normal \\(shading normal XYZ\\): looked for normal.X,normal.Y,normal.Z.*input_4.exr has channels: B, G, R, m2.B, m2.G, m2.R")

bnr_cli_test(missing_spp RC 1 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr -o ${BNR_CLI_DIR}/x.exr
  REGEX "missing channels for role spp.*--spp N")

bnr_cli_test(output_is_input RC 2 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       -o ${BNR_CLI_DEMO}/./gbuffer.exr
  REGEX "bnr: error: -o [^\n]*gbuffer.exr is the same file as the input --gbuffer [^\n]*; refusing to overwrite an input")

bnr_cli_test(spp_zero RC 2 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 0 -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: --spp must be finite and in \\[1, ")

bnr_cli_test(spp_nan RC 2 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp nan -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: ")

bnr_cli_test(nonfinite_default_is_error RC 1 REQUIRES cli_demo cli_nonfinite
  ARGS reconstruct --input ${BNR_CLI_DIR}/input_nan.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4 -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: 2 pixels have NaN, Inf or huge \\(\\|x\\| > 1e19\\) values \\(the first: [^\n]*input_nan.exr, channel m2.G at pixel \\(x=5, y=3\\) = nan\\); .*--nonfinite repair")

bnr_cli_test(nonfinite_repair RC 0 REQUIRES cli_demo cli_nonfinite
  ARGS reconstruct --input ${BNR_CLI_DIR}/input_nan.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       --nonfinite repair -o ${BNR_CLI_DIR}/out_repaired.exr
  REGEX "bnr: warning: 2 pixels have NaN, Inf or huge \\(\\|x\\| > 1e19\\) values")

# --- directly visible emission: the generic layout's channels, found by name and used ---
add_test(NAME cli.make_emission COMMAND bnr_io_tests --gtest_filter=CliFixture.WriteEmissionCopies)
set_tests_properties(cli.make_emission PROPERTIES
  LABELS "cli" FIXTURES_SETUP cli_emission FIXTURES_REQUIRED cli_demo
  ENVIRONMENT "BNR_EMISSION_FRAME_IN=${BNR_CLI_DEMO}/input_4.exr;BNR_EMISSION_GBUFFER_IN=${BNR_CLI_DEMO}/gbuffer.exr;BNR_EMISSION_OUT=${BNR_CLI_DIR}"
  FAIL_REGULAR_EXPRESSION "SKIPPED|FAILED")

bnr_cli_test(reconstruct_emission RC 0 REQUIRES cli_emission
  ARGS reconstruct --input ${BNR_CLI_DIR}/frame_emission.exr --gbuffer ${BNR_CLI_DIR}/gbuffer_emission.exr --spp 4
       -o ${BNR_CLI_DIR}/out_emission.exr
  REGEX "emission +[^\n]*frame_emission.exr: emission.R, emission.G, emission.B \\(generic layout\\)\nm2_emission +[^\n]*frame_emission.exr: m2.emission.R, m2.emission.G, m2.emission.B \\(generic layout\\)\nconverged_emission [^\n]*gbuffer_emission.exr: emission.R, emission.G, emission.B \\(generic layout\\)\nemission: the frame's \\([^\n]*frame_emission.exr: emission.\\*, [^\n]*frame_emission.exr: m2.emission.\\*\\) taken out before filtering; added back: the converged emission \\([^\n]*gbuffer_emission.exr: emission.\\*\\) as it is\nemission semantics: exact \\(generic layout: m2.emission is the mean of L\\^2 - \\(L - e\\)\\^2.*wrote ")

# --emission-balance-levels 3: the converged emission keeps the frame's energy, and the output says so.
bnr_cli_test(reconstruct_emission_balanced RC 0 REQUIRES cli_emission
  ARGS reconstruct --input ${BNR_CLI_DIR}/frame_emission.exr --gbuffer ${BNR_CLI_DIR}/gbuffer_emission.exr --spp 4
       --emission-balance-levels 3 -o ${BNR_CLI_DIR}/out_emission_balanced.exr
  REGEX "added back: the converged emission \\([^\n]*gbuffer_emission.exr: emission.\\*\\) with the frame's emission energy \\(balanced over 3 levels\\)")

# What the emission channels mean: as asked, and a contradiction named.
bnr_cli_test(reconstruct_emission_semantics_squared RC 0 REQUIRES cli_emission
  ARGS reconstruct --input ${BNR_CLI_DIR}/frame_emission.exr --gbuffer ${BNR_CLI_DIR}/gbuffer_emission.exr --spp 4
       --emission-semantics squared -o ${BNR_CLI_DIR}/out_emission_squared.exr
  REGEX "emission semantics: squared \\(as requested\\)"
  NOT_REGEX "warning")
bnr_cli_test(bad_emission_semantics RC 2 REQUIRES cli_emission
  ARGS reconstruct --input ${BNR_CLI_DIR}/frame_emission.exr --gbuffer ${BNR_CLI_DIR}/gbuffer_emission.exr --spp 4
       --emission-semantics guess -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: [^\n]*--emission-semantics[^\n]*guess")
bnr_cli_test(bad_scale_selection RC 2 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       --scale-selection wide -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: [^\n]*--scale-selection[^\n]*wide")
bnr_cli_test(bad_risk_tolerance RC 2 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       --risk-tolerance 0 -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: [^\n]*risk_tolerance must be in \\(0, 100\\], got 0")
bnr_cli_test(bad_fallback_window RC 2 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       --fallback-window 32 -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: [^\n]*fallback_window must be 0 \\(off\\) or odd in \\[3, 255\\] pixels, got 32")
# The energy limit: the output says how far its mean luminance is from the input's, and whether the
# limit held it (tests/test_energy_limit.cpp has the numbers).
bnr_cli_test(energy_within_limit RC 0 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       -o ${BNR_CLI_DIR}/out_energy.exr
  REGEX "energy: the output's mean luminance is [-+][0-9]+\\.[0-9]+% from the input's, within the energy limit \\(\\+/-0\\.250%\\)")
bnr_cli_test(energy_limit_off RC 0 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       --energy-tolerance 0 -o ${BNR_CLI_DIR}/out_energy_off.exr
  REGEX "energy: the output's mean luminance is [-+][0-9]+\\.[0-9]+% from the input's \\(no energy limit\\)")
# The stock Cornell crop at N = 4: the converged emission added back is 0.10% above the frame's
# total; a limit of 0.05% holds it there.
bnr_cli_test(energy_at_limit RC 0 REQUIRES cli_demo
  ARGS reconstruct --input ${CMAKE_CURRENT_LIST_DIR}/data/stock/stock_cornell_frame_n4.exr
       --gbuffer ${CMAKE_CURRENT_LIST_DIR}/data/stock/stock_cornell_gbuffer.exr --spp 4
       --energy-tolerance 0.0005 -o ${BNR_CLI_DIR}/out_energy_at_limit.exr
  REGEX "energy: the output's mean luminance is \\+0\\.050% from the input's: at the energy limit \\(\\+/-0\\.050%\\)")
bnr_cli_test(bad_energy_tolerance RC 2 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       --energy-tolerance 1.5 -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: [^\n]*energy_tolerance must be 0 \\(off\\) or in \\(0, 1\\][^\n]*got 1\\.5")
# --debug-layers: the filtered mean, the remap variance and what the method chose, by name.
add_test(NAME cli.debug_layers_named COMMAND bnr_io_tests --gtest_filter=CliFixture.DebugLayersAreNamed)
set_tests_properties(cli.debug_layers_named PROPERTIES
  LABELS "cli" FIXTURES_REQUIRED cli_out ENVIRONMENT "BNR_DEBUG_LAYERS_EXR=${BNR_CLI_DIR}/out.exr"
  FAIL_REGULAR_EXPRESSION "SKIPPED|FAILED")

bnr_cli_test(bad_emission_balance_levels RC 2 REQUIRES cli_emission
  ARGS reconstruct --input ${BNR_CLI_DIR}/frame_emission.exr --gbuffer ${BNR_CLI_DIR}/gbuffer_emission.exr --spp 4
       --emission-balance-levels 13 -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: [^\n]*--emission-balance-levels[^\n]*13")

# Without a G-buffer emission the frame's own is added back, and the output says so.
bnr_cli_test(reconstruct_emission_own RC 0 REQUIRES cli_emission
  ARGS reconstruct --input ${BNR_CLI_DIR}/frame_emission.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       -o ${BNR_CLI_DIR}/out_emission_own.exr
  REGEX "added back: the frame's own"
  NOT_REGEX "converged_emission ")

# Without emission channels nothing is separated; a G-buffer emission alone is reported unused.
bnr_cli_test(reconstruct_converged_emission_unused RC 0 REQUIRES cli_emission
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DIR}/gbuffer_emission.exr --spp 4
       -o ${BNR_CLI_DIR}/out_emission_unused.exr
  REGEX "emission: none separated.*bnr: warning: the converged emission \\([^\n]*gbuffer_emission.exr: emission.\\*\\) is not used: the frame has no emission channels")

# --channels emission=none: the poster as stated, on a frame that has emission channels.
bnr_cli_test(reconstruct_emission_off RC 0 REQUIRES cli_emission
  ARGS reconstruct --input ${BNR_CLI_DIR}/frame_emission.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       --channels emission=none -o ${BNR_CLI_DIR}/out_emission_off.exr
  REGEX "emission: none separated \\(--channels emission=none\\)"
  NOT_REGEX "warning")

bnr_cli_test(emission_without_second_moment RC 1 REQUIRES cli_emission
  ARGS reconstruct --input ${BNR_CLI_DIR}/frame_emission_no_m2.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: the frame's emission \\([^\n]*frame_emission_no_m2.exr: emission.\\*\\) has no second moment: give m2.emission.R/G/B")

# emission.B missing: the three channels are not an emission image; its second moment alone is refused.
bnr_cli_test(emission_missing_channel RC 1 REQUIRES cli_emission
  ARGS reconstruct --input ${BNR_CLI_DIR}/frame_emission_rg.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: a second moment of the emission \\([^\n]*frame_emission_rg.exr: m2.emission.\\*\\) but no emission.R/G/B in the input files")

bnr_cli_test(emission_size_mismatch RC 1 REQUIRES cli_emission cli_mask
  ARGS reconstruct --input ${BNR_CLI_DIR}/frame_emission.exr --gbuffer ${BNR_CLI_DIR}/mask.exr --spp 4
       -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: size mismatch: [^\n]*frame_emission.exr is 64 x 64 but [^\n]*mask.exr is 32 x 32")

# --- bring your own mean ---
bnr_cli_test(reconstruct_host_mean RC 0 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       --mean ${BNR_CLI_DEMO}/reference.exr -o ${BNR_CLI_DIR}/out_host_mean.exr --debug-layers
  REGEX "mean: the host's \\([^\n]*reference.exr: R, G, B\\) replaces the filtered mean.*wrote ")
bnr_cli_test(host_mean_size_mismatch RC 1 REQUIRES cli_demo cli_mask
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       --mean ${BNR_CLI_DIR}/mask.exr -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: --mean [^\n]*mask.exr is 32 x 32 but the frame is 64 x 64")
bnr_cli_test(host_mean_missing_channels RC 1 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       --mean ${BNR_CLI_DEMO}/gbuffer.exr -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: --mean [^\n]*gbuffer.exr: needs channels R, G, B; the file has albedo.B")

bnr_cli_test(truncated_input RC 1 REQUIRES cli_demo cli_truncated
  ARGS reconstruct --input ${BNR_CLI_DIR}/input_truncated.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4 -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: [^\n]*input_truncated.exr: ")

bnr_cli_test(size_mismatch RC 1 REQUIRES cli_demo cli_mask
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DIR}/mask.exr --spp 4 -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: size mismatch: [^\n]*input_4.exr is 64 x 64 but [^\n]*mask.exr is 32 x 32")

bnr_cli_test(bad_override RC 2 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       --channels colour=R,G,B -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: --channels 'colour=R,G,B': unknown role 'colour'")

bnr_cli_test(override_missing_channel RC 1 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       --channels depth=dd.T -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: --channels depth=dd.T: no channel 'dd.T' in ")

bnr_cli_test(bad_setting RC 2 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       --sigma0 -3 -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: invalid settings: .*sigma0")

bnr_cli_test(bad_marginal RC 2 REQUIRES cli_demo
  ARGS reconstruct --input ${BNR_CLI_DEMO}/input_4.exr --gbuffer ${BNR_CLI_DEMO}/gbuffer.exr --spp 4
       --marginal gamma -o ${BNR_CLI_DIR}/x.exr
  REGEX "bnr: error: [^\n]*--marginal[^\n]*gamma")

bnr_cli_test(usage RC 2 ARGS reconstruct REGEX "bnr: error: .*required")
bnr_cli_test(no_subcommand RC 2 ARGS "" REGEX "bnr: error: ")

# --- Mitsuba 3 (only where the python package is installed): render, auto-detect, reconstruct ---
find_program(BNR_PYTHON3 python3)
if(BNR_PYTHON3)
  execute_process(COMMAND ${BNR_PYTHON3} -c "import mitsuba as mi; mi.set_variant('scalar_rgb')"
                  RESULT_VARIABLE bnr_mitsuba_rc OUTPUT_QUIET ERROR_QUIET)
  if(bnr_mitsuba_rc EQUAL 0)
    set(BNR_MITSUBA_SCRIPT ${CMAKE_CURRENT_BINARY_DIR}/bnr_render_mitsuba.py)
    # The snippet of docs/cli.md, with the output folder as an argument.
    file(WRITE ${BNR_MITSUBA_SCRIPT} [=[
import os, sys
import mitsuba as mi
mi.set_variant('scalar_rgb')
out, spp, size = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
os.makedirs(out, exist_ok=True)
scene_dict = mi.cornell_box()
scene_dict['sensor']['film'] = {'type': 'hdrfilm', 'width': size, 'height': size, 'rfilter': {'type': 'box'}}
scene_dict['sensor']['sampler'] = {'type': 'independent', 'sample_count': spp}
scene_dict['integrator'] = {'type': 'moment', 'img': {'type': 'aov', 'aovs': '', 'img': {'type': 'path'}}}
scene = mi.load_dict(scene_dict)
mi.render(scene, spp=spp)
scene.sensors()[0].film().bitmap().write(os.path.join(out, 'frame.exr'))
scene_dict['integrator'] = {'type': 'aov', 'aovs': 'nn:sh_normal,dd:depth,alb:albedo,pp:position'}
scene = mi.load_dict(scene_dict)
mi.render(scene, spp=spp)
scene.sensors()[0].film().bitmap().write(os.path.join(out, 'gbuffer.exr'))
]=])
    add_test(NAME cli.mitsuba_render COMMAND ${BNR_PYTHON3} ${BNR_MITSUBA_SCRIPT} ${BNR_CLI_DIR}/mitsuba 4 32)
    set_tests_properties(cli.mitsuba_render PROPERTIES LABELS "cli;mitsuba" TIMEOUT 300
      FIXTURES_SETUP cli_mitsuba FIXTURES_REQUIRED cli_clean)
    bnr_cli_test(mitsuba_reconstruct RC 0 REQUIRES cli_mitsuba
      ARGS reconstruct --input ${BNR_CLI_DIR}/mitsuba/frame.exr --gbuffer ${BNR_CLI_DIR}/mitsuba/gbuffer.exr --spp 4
           -o ${BNR_CLI_DIR}/mitsuba/out.exr
      REGEX "mean +[^\n]*frame.exr: img.img.R, img.img.G, img.img.B[^\n]*\nm2 +[^\n]*frame.exr: m2_img.img.R, m2_img.img.G, m2_img.img.B[^\n]*\nnormal +[^\n]*gbuffer.exr: nn.X, nn.Y, nn.Z[^\n]*\ndepth +[^\n]*gbuffer.exr: dd.T.*wrote ")
  endif()
endif()

# Nothing above may have written x.exr (every failing run stops before writing) or a temporary file.
add_test(NAME cli.no_stray_outputs
  COMMAND sh -c "test ! -e '${BNR_CLI_DIR}/x.exr' && ! ls -a '${BNR_CLI_DIR}' '${BNR_CLI_DEMO}' | grep -q '\\.tmp-'")
set_tests_properties(cli.no_stray_outputs PROPERTIES LABELS "cli"
  DEPENDS "cli.missing_file;cli.missing_channel;cli.missing_spp;cli.output_is_input;cli.spp_zero;cli.spp_nan;cli.nonfinite_default_is_error;cli.truncated_input;cli.size_mismatch;cli.bad_override;cli.override_missing_channel;cli.bad_setting;cli.reconstruct;cli.nonfinite_repair;cli.emission_without_second_moment;cli.emission_missing_channel;cli.emission_size_mismatch;cli.host_mean_size_mismatch;cli.host_mean_missing_channels"
  FIXTURES_REQUIRED cli_demo)

# Killed while writing (SIGKILL on the temporary file's creation, and at random times): the output
# path holds the earlier file or the complete new one, inputs are unchanged, and the next write
# removes the leftovers (docs/reliability.md).
if(BNR_PYTHON3)
  add_test(NAME cli.kill_mid_write
           COMMAND ${BNR_PYTHON3} ${CMAKE_CURRENT_LIST_DIR}/cli_kill_mid_write.py $<TARGET_FILE:bnr_cli> ${BNR_CLI_DIR}/kill)
  set_tests_properties(cli.kill_mid_write PROPERTIES LABELS "cli" TIMEOUT 300
    ENVIRONMENT "VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json;BNR_DEVICE="
    FIXTURES_REQUIRED cli_clean PASS_REGULAR_EXPRESSION "OK: the output was always")
endif()
