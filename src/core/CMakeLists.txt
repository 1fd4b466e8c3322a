add_library(inkpass_core STATIC
  aov.cpp
  byte_size.cpp
  compare.cpp
  diagnostics.cpp
  footprint.cpp
  image.cpp
  metadata.cpp
  parallel.cpp
  perceptual.cpp
  process.cpp
  shell_words.cpp
  simd.cpp
  text.cpp
  vec.cpp
)
target_include_directories(inkpass_core PUBLIC ${PROJECT_SOURCE_DIR}/src ${PROJECT_BINARY_DIR}/generated)
target_link_libraries(inkpass_core PUBLIC TBB::tbb PRIVATE inkpass_warnings)
