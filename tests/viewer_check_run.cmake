# cmake -DEXE=<program> -DARGS=<arguments separated by |> -DRC=<exit code> -DREGEX=<regex> -P viewer_check_run.cmake
# Runs the program and checks both its exit code and its output, so a crash can never pass as an
# expected failure.
string(REPLACE "|" ";" ARGS "${ARGS}")
execute_process(COMMAND ${EXE} ${ARGS} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
set(all "${out}${err}")
string(REPLACE ";" " " shown "${ARGS}")
if(NOT "${rc}" STREQUAL "${RC}")
  message(FATAL_ERROR "${EXE} ${shown}\nexit code '${rc}', expected ${RC}\n--- output ---\n${all}")
endif()
if(NOT all MATCHES "${REGEX}")
  message(FATAL_ERROR "${EXE} ${shown}\noutput does not match '${REGEX}'\n--- output ---\n${all}")
endif()
message("${all}")
