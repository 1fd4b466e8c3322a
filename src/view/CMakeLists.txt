# inkpass view: the look-development viewer (session, display conversion, HTTP server) and
# its page, embedded in the binary.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

set(INKPASS_VIEW_WEB
  ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html
  ${CMAKE_CURRENT_SOURCE_DIR}/web/viewer.js
  ${CMAKE_CURRENT_SOURCE_DIR}/web/viewer.css)
set(INKPASS_VIEW_ASSETS ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
add_custom_command(
  OUTPUT ${INKPASS_VIEW_ASSETS}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${INKPASS_VIEW_ASSETS} -DNAMESPACE=inkpass::view
          "-DINPUTS=kIndexHtml=${CMAKE_CURRENT_SOURCE_DIR}/web/index.html|kViewerJs=${CMAKE_CURRENT_SOURCE_DIR}/web/viewer.js|kViewerCss=${CMAKE_CURRENT_SOURCE_DIR}/web/viewer.css"
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
  DEPENDS ${INKPASS_VIEW_WEB} ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
  COMMENT "Embedding the viewer's page"
  VERBATIM)

add_library(inkpass_view STATIC
  display.cpp
  session.cpp
  server.cpp
  ${INKPASS_VIEW_ASSETS}
)
target_include_directories(inkpass_view PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(inkpass_view
  PUBLIC inkpass_graph inkpass_core nlohmann_json::nlohmann_json
  PRIVATE inkpass_nodes inkpass_io PkgConfig::HTTPLIB inkpass_warnings)
