# bnr_embed_shaders(target SHADER...): compiles each compute shader to SPIR-V at build time and
# makes `#include "spirv/<name>.h"` (a uint32_t array bnr_spirv_<name>) available to `target`.
function(bnr_embed_shaders target)
  set(out_dir ${CMAKE_CURRENT_BINARY_DIR}/generated/spirv)
  file(MAKE_DIRECTORY ${out_dir})
  set(headers)
  foreach(src IN LISTS ARGN)
    get_filename_component(name ${src} NAME_WE)
    set(header ${out_dir}/${name}.h)
    add_custom_command(
      OUTPUT ${header}
      COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.0 --quiet --vn bnr_spirv_${name}
              --depfile ${header}.d -I${PROJECT_SOURCE_DIR}/shaders -o ${header} ${src}
      DEPENDS ${src}
      DEPFILE ${header}.d
      COMMENT "Compiling shader ${name}.comp to SPIR-V"
      VERBATIM)
    list(APPEND headers ${header})
  endforeach()
  target_sources(${target} PRIVATE ${headers})
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
endfunction()
