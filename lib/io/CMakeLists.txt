# bnr_io: EXR and PNG input/output, the channel layouts and frame reading of the CLI (OpenEXR, stb_image_write).
# Not part of the core library, which depends on Vulkan only.
find_path(BNR_STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb REQUIRED)

add_library(bnr_io STATIC
  src/exr.cpp
  src/frame.cpp
  src/layout.cpp
  src/png.cpp
)
add_library(bnr::io ALIAS bnr_io)
target_include_directories(bnr_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(bnr_io SYSTEM PRIVATE ${BNR_STB_INCLUDE_DIR})
target_link_libraries(bnr_io PUBLIC bnr PRIVATE OpenEXR::OpenEXR)
bnr_set_warnings(bnr_io)
