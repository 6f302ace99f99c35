add_subdirectory(cli)
add_subdirectory(embed_minimal)
add_subdirectory(pathtracer)
