# bnr_pathtracer: a small progressive GPU path tracer (GLSL compute, analytic shapes) that keeps on
# the GPU what bnr consumes (M1, M2, N, G-buffer) and records bnr into the same command buffer.
if(NOT COMMAND bnr_embed_shaders)
  include(EmbedShaders)
endif()
add_executable(bnr_pathtracer main.cpp)
bnr_embed_shaders(bnr_pathtracer ${CMAKE_CURRENT_SOURCE_DIR}/pt_trace.comp)
target_link_libraries(bnr_pathtracer PRIVATE bnr::bnr bnr_io bnr_analysis)
bnr_set_warnings(bnr_pathtracer)
