# Which Python the module is built for and its tests run with.
#
# The tests need numpy and pytest for that interpreter. The first python3 on PATH is often not the
# one that has them: a pyenv shim or an activated venv comes before /usr/bin/python3, for which
# scripts/install-deps.sh installs Debian's python3-numpy and python3-pytest. FindPython would take
# the first on PATH and the tests would then fail on an ImportError. So, unless the user named one
# (-DPython_EXECUTABLE=...), the first python3 on PATH that imports both is chosen, then
# /usr/bin/python3; when none does, FindPython's own choice stands and configure says why the
# Python tests will fail.
function(bnr_pick_python_with_test_modules)
  if(DEFINED Python_EXECUTABLE OR DEFINED CACHE{Python_EXECUTABLE})
    return()
  endif()
  set(candidates "")
  if(CMAKE_HOST_UNIX)
    string(REPLACE ":" ";" path_dirs "$ENV{PATH}")
  else()
    set(path_dirs "$ENV{PATH}")
  endif()
  foreach(dir IN LISTS path_dirs)
    foreach(name python3 python)
      if(dir AND EXISTS "${dir}/${name}" AND NOT IS_DIRECTORY "${dir}/${name}")
        list(APPEND candidates "${dir}/${name}")
      endif()
    endforeach()
  endforeach()
  list(APPEND candidates /usr/bin/python3)
  list(REMOVE_DUPLICATES candidates)
  foreach(candidate IN LISTS candidates)
    execute_process(COMMAND "${candidate}" -c "import numpy, pytest"
                    RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET TIMEOUT 60)
    if(rc EQUAL 0)
      message(STATUS "Python for the module and its tests: ${candidate} (imports numpy and pytest)")
      set(Python_EXECUTABLE "${candidate}" CACHE FILEPATH
          "Python interpreter the module is built for (chosen: it imports numpy and pytest)")
      return()
    endif()
  endforeach()
  message(STATUS "No python3 on PATH imports both numpy and pytest: the Python tests will fail "
                 "until they are installed (Debian: apt-get install python3-numpy python3-pytest), "
                 "or name an interpreter with -DPython_EXECUTABLE=...")
endfunction()
