# Benchmarks: built with the tests, never run by CTest.
add_executable(bnr_bench_reconstruct bench_reconstruct.cpp)
target_link_libraries(bnr_bench_reconstruct PRIVATE bnr bnr_synthetic)
bnr_set_warnings(bnr_bench_reconstruct)
