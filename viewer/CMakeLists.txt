# bnr_viewer: the interactive GLFW + Vulkan + Dear ImGui viewer (docs/viewer.md). It uses the library
# exactly as any host does (Context::borrow + Reconstructor::record) and the path tracer component.
if(NOT COMMAND bnr_embed_shaders)
  include(EmbedShaders)
endif()

add_executable(bnr_viewer
  main.cpp
  options.cpp
  vulkan_device.cpp
  swapchain.cpp
  gpu_commands.cpp
  live_source.cpp
  exr_source.cpp
  image_upload.cpp
  reconstruction.cpp
  compositor.cpp
  view_state.cpp
  readback.cpp
  analysis_worker.cpp
  gpu_timer.cpp
  exporter.cpp
  reference_file.cpp
  ui_panels.cpp
  engine.cpp
  display_images.cpp
  viewer_app.cpp
)
bnr_embed_shaders(bnr_viewer ${CMAKE_CURRENT_SOURCE_DIR}/fullscreen.vert ${CMAKE_CURRENT_SOURCE_DIR}/composite.frag)
target_link_libraries(bnr_viewer PRIVATE bnr_pathtracer_core bnr_io bnr_analysis glfw PkgConfig::IMGUI Vulkan::Vulkan)
# Dear ImGui's headers are third-party: no warnings from them.
find_path(BNR_IMGUI_BACKENDS_DIR imgui_impl_vulkan.h PATHS ${IMGUI_INCLUDE_DIRS} PATH_SUFFIXES backends REQUIRED)
target_include_directories(bnr_viewer SYSTEM PRIVATE ${IMGUI_INCLUDE_DIRS} ${BNR_IMGUI_BACKENDS_DIR})
bnr_set_warnings(bnr_viewer)
