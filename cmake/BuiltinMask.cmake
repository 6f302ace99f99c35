# bnr_add_builtin_mask(target)
#
# Embeds the default blue-noise mask, bnr::Mask::generate({128, 4, 1, 1.9}), into `target`:
#  - builds the host tool bnr_generate_builtin_mask from tools/generate_builtin_mask.cpp and the
#    library's own lib/src/mask.cpp and lib/src/error.cpp (compiled with BNR_MASK_NO_BUILTIN, which
#    leaves Mask::builtin() out, since the tool's job is to produce the data it reads);
#  - runs it at build time to write ${CMAKE_CURRENT_BINARY_DIR}/builtin_mask.cpp, which defines
#    bnr_builtin_mask_values / _size / _channels (extern "C"); it reruns whenever the tool is rebuilt,
#    i.e. whenever mask.cpp changes;
#  - adds that file to `target`'s sources (Mask::builtin() in mask.cpp refers to those symbols).
# The tool runs on the build machine, so a cross build needs a host-built tool instead.
function(bnr_add_builtin_mask target)
  if(NOT TARGET ${target})
    message(FATAL_ERROR "bnr_add_builtin_mask: '${target}' is not a target")
  endif()
  set(root "${CMAKE_CURRENT_FUNCTION_LIST_DIR}/..")
  cmake_path(NORMAL_PATH root)

  if(NOT TARGET bnr_generate_builtin_mask)
    add_executable(bnr_generate_builtin_mask
      "${root}/tools/generate_builtin_mask.cpp"
      "${root}/lib/src/mask.cpp"
      "${root}/lib/src/error.cpp")
    target_include_directories(bnr_generate_builtin_mask PRIVATE "${root}/lib/include")
    target_compile_features(bnr_generate_builtin_mask PRIVATE cxx_std_20)
    target_compile_definitions(bnr_generate_builtin_mask PRIVATE BNR_MASK_NO_BUILTIN)
    # Generation takes ~0.5 s optimised and several times that at -O0: optimise the tool in Debug too.
    if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
      target_compile_options(bnr_generate_builtin_mask PRIVATE $<$<CONFIG:Debug>:-O2>)
    endif()
    bnr_set_warnings(bnr_generate_builtin_mask)
  endif()

  set(out "${CMAKE_CURRENT_BINARY_DIR}/builtin_mask.cpp")
  add_custom_command(
    OUTPUT "${out}"
    COMMAND bnr_generate_builtin_mask "${out}"
    DEPENDS bnr_generate_builtin_mask
    COMMENT "Generating the built-in 128x128x4 blue-noise mask"
    VERBATIM)
  target_sources(${target} PRIVATE "${out}")
endfunction()
