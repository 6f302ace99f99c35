include(EmbedShaders)

add_library(bnr STATIC
  src/context.cpp
  src/device_functions.cpp
  src/emission_inputs.cpp
  src/error.cpp
  src/gpu_resources.cpp
  src/level_reuse.cpp
  src/mask.cpp
  src/pass_timer.cpp
  src/pipelines.cpp
  src/reconstructor.cpp
  src/reference.cpp
  src/settings.cpp)
# A static library built with the sanitizers (cmake/BnrSanitizers.cmake) needs their runtime in
# whatever links it, the installed package's consumers included.
if(BNR_SANITIZE)
  target_link_options(bnr INTERFACE -fsanitize=${BNR_SANITIZE})
endif()
add_library(bnr::bnr ALIAS bnr)
target_include_directories(bnr
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${PROJECT_SOURCE_DIR}/shaders ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(bnr PUBLIC Vulkan::Vulkan PRIVATE $<BUILD_INTERFACE:glm::glm>)
target_compile_features(bnr PUBLIC cxx_std_20)
bnr_set_warnings(bnr)
bnr_embed_shaders(bnr
  ${PROJECT_SOURCE_DIR}/shaders/prepare.comp
  ${PROJECT_SOURCE_DIR}/shaders/atrous.comp
  ${PROJECT_SOURCE_DIR}/shaders/remap.comp
  ${PROJECT_SOURCE_DIR}/shaders/emission_balance.comp
  ${PROJECT_SOURCE_DIR}/shaders/risk.comp
  ${PROJECT_SOURCE_DIR}/shaders/gate_tiles.comp
  ${PROJECT_SOURCE_DIR}/shaders/fallback.comp
  ${PROJECT_SOURCE_DIR}/shaders/local_variance.comp)
include(BuiltinMask OPTIONAL RESULT_VARIABLE bnr_have_builtin_mask)
if(bnr_have_builtin_mask)
  bnr_add_builtin_mask(bnr)
endif()

# Synthetic scenes with a known ground truth (tests and the demo; not installed).
add_library(bnr_synthetic STATIC synthetic/src/scene.cpp)
target_include_directories(bnr_synthetic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/synthetic/include)
target_link_libraries(bnr_synthetic PUBLIC bnr)
bnr_set_warnings(bnr_synthetic)

# The exported package: find_package(bnr) -> bnr::bnr.
include(CMakePackageConfigHelpers)
install(TARGETS bnr EXPORT bnrTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/bnr DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT bnrTargets NAMESPACE bnr:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bnr)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/bnrConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/bnrConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bnr)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/bnrConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/bnrConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/bnrConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bnr)
