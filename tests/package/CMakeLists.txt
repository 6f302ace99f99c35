# A tiny consumer project: builds the embedding example against the *installed* bnr package.
cmake_minimum_required(VERSION 3.25)
project(bnr_consumer LANGUAGES CXX)
find_package(bnr REQUIRED CONFIG)
add_executable(consumer ${BNR_EXAMPLE_SOURCE})
target_link_libraries(consumer PRIVATE bnr::bnr)
