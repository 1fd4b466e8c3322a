find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc)
pkg_check_modules(HWY REQUIRED IMPORTED_TARGET GLOBAL libhwy libhwy-contrib)

# One file per node type: NAME.cpp defines `const graph::NodeSpec& NAME_spec()`. Adding a node
# type is adding its file to this list (docs/adding-a-node.md): the registry is generated
# from it.
set(INKPASS_NODE_FILES
  add.cpp
  blur.cpp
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
set(INKPASS_NODE_DECLARATIONS "")
set(INKPASS_NODE_ENTRIES "")
foreach(file IN LISTS INKPASS_NODE_FILES)
  get_filename_component(name ${file} NAME_WE)
  string(APPEND INKPASS_NODE_DECLARATIONS "const graph::NodeSpec& ${name}_spec();\n")
  string(APPEND INKPASS_NODE_ENTRIES "             &${name}_spec,\n")
endforeach()
configure_file(registry.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/registry.cpp @ONLY)

add_library(inkpass_nodes STATIC
  opencv_support.cpp
  node_support.cpp
  morphology.cpp
  ${INKPASS_NODE_FILES}
  ${CMAKE_CURRENT_BINARY_DIR}/registry.cpp
)
target_include_directories(inkpass_nodes PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(inkpass_nodes
  PUBLIC inkpass_graph inkpass_core opencv_core opencv_imgproc
  PRIVATE inkpass_io inkpass_tam PkgConfig::HWY inkpass_warnings)
# The SIMD kernels must round as their scalar references do: GCC contracts a * b + c into
# an FMA on AVX2/AVX-512 targets unless told not to (tests/nodes/kernel_simd_test.cpp).
target_compile_options(inkpass_nodes PRIVATE -ffp-contract=off)
