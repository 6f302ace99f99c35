# Benchmarks: built with the tests, never run by CTest (docs/benchmarks.md).
add_executable(bnr_bench_reconstruct bench_reconstruct.cpp trivial_pass.cpp)
target_link_libraries(bnr_bench_reconstruct PRIVATE bnr bnr_io bnr_synthetic Vulkan::Vulkan)
bnr_set_warnings(bnr_bench_reconstruct)
bnr_embed_shaders(bnr_bench_reconstruct ${CMAKE_CURRENT_SOURCE_DIR}/trivial_pass.comp)
