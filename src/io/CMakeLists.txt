add_library(inkpass_io STATIC
  atomic_file.cpp
  checked_file.cpp
  color.cpp
  exr_chunks.cpp
  exr_io.cpp
  exr_zip.cpp
  frames.cpp
  image_io.cpp
  oiio_io.cpp
  png_encoder.cpp
)
target_include_directories(inkpass_io PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(inkpass_io PRIVATE
  INKPASS_BUNDLED_OCIO_CONFIG="${PROJECT_SOURCE_DIR}/samples/ocio/config.ocio")
target_link_libraries(inkpass_io
  PUBLIC inkpass_core
  PRIVATE OpenEXR::OpenEXR OpenEXR::OpenEXRCore PkgConfig::DEFLATE ZLIB::ZLIB Imath::Imath OpenImageIO::OpenImageIO PkgConfig::OCIO inkpass_warnings)
# The PNG filters are byte loops that gcc vectorises at -O3 only.
set_source_files_properties(png_encoder.cpp PROPERTIES COMPILE_OPTIONS -O3)
