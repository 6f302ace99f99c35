add_executable(bnr_embed_minimal main.cpp)
target_link_libraries(bnr_embed_minimal PRIVATE bnr::bnr)
bnr_set_warnings(bnr_embed_minimal)
