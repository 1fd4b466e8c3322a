find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc)
pkg_check_modules(HWY REQUIRED IMPORTED_TARGET GLOBAL libhwy libhwy-contrib)

add_library(inkpass_nodes STATIC
  all_nodes.cpp
  node_support.cpp
  morphology.cpp
  add.cpp
  blur.cpp
  cel_shade.cpp

  cel_shade.cpp

  colorspace.cpp
  constant.cpp
  dilate.cpp
  erode.cpp
  grade.cpp
  hatch.cpp
  mix.cpp
  multiply.cpp
  outline.cpp
  over.cpp
  read.cpp
  screen.cpp
  shuffle.cpp
  write.cpp
)
target_include_directories(inkpass_nodes PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(inkpass_nodes
  PUBLIC inkpass_graph inkpass_core opencv_core opencv_imgproc
  PRIVATE inkpass_io inkpass_tam PkgConfig::HWY inkpass_warnings)
# The SIMD kernels must round as their scalar references do: GCC contracts a * b + c into
# an FMA on AVX2/AVX-512 targets unless told not to (tests/nodes/kernel_simd_test.cpp).
target_compile_options(inkpass_nodes PRIVATE -ffp-contract=off)
