# bnr_pathtracer: a small progressive GPU path tracer (GLSL compute, analytic shapes) that keeps on
# the GPU what bnr consumes (M1, M2, N, G-buffer) and records bnr into the same command buffer.
if(NOT COMMAND bnr_embed_shaders)
  include(EmbedShaders)
endif()

# The tracer as a component (scenes, the trace pipeline, Vulkan helpers): used by the
# command-line tool below and by the viewer.
add_library(bnr_pathtracer_core STATIC scene.cpp tracer.cpp vk_util.cpp validation.cpp headless_device.cpp)
bnr_embed_shaders(bnr_pathtracer_core ${CMAKE_CURRENT_SOURCE_DIR}/pt_trace.comp)
target_include_directories(bnr_pathtracer_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(bnr_pathtracer_core PUBLIC bnr::bnr Vulkan::Vulkan)
bnr_set_warnings(bnr_pathtracer_core)

add_executable(bnr_pathtracer main.cpp)
target_link_libraries(bnr_pathtracer PRIVATE bnr_pathtracer_core bnr_io bnr_analysis)
bnr_set_warnings(bnr_pathtracer)
