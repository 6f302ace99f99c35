# bnr_set_warnings(target): the project's warning flags, as errors unless BNR_WARNINGS_AS_ERRORS=OFF.
function(bnr_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
    -Wno-missing-field-initializers)  # Vulkan structs are zero-initialised after their sType
  if(BNR_WARNINGS_AS_ERRORS)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
