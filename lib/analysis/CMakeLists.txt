# bnr_analysis: host-side quality metrics (pMSE, low-frequency fractions, spectra, edge masks) and the
# report of `bnr analyze` (analyze.hpp), used by the CLI, the examples and the test suite. No GPU, no external FFT.
add_library(bnr_analysis STATIC
  src/fft.cpp
  src/blur.cpp
  src/spectrum.cpp
  src/metrics.cpp
  src/edge.cpp
  src/report.cpp
  src/regions.cpp
  src/json_text.cpp
  src/analyze.cpp
  src/analyze_spectra.cpp
)
add_library(bnr::analysis ALIAS bnr_analysis)
target_include_directories(bnr_analysis PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
)
target_link_libraries(bnr_analysis PUBLIC bnr)
target_compile_features(bnr_analysis PUBLIC cxx_std_20)
bnr_set_warnings(bnr_analysis)
