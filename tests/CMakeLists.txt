find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

add_executable(inkpass_tests
  support/test_support.cpp
  golden/render_golden_test.cpp

  core/aov_test.cpp
  core/byte_size_test.cpp
  core/shell_words_test.cpp
  core/compare_test.cpp
  core/perceptual_test.cpp
  core/image_test.cpp
  core/parallel_test.cpp
  handdrawn/cel_shade_test.cpp
  handdrawn/outline_test.cpp
  handdrawn/hatch_test.cpp
  graph/diagnostics_test.cpp

  graph/engine_test.cpp
  graph/region_test.cpp
  graph/jsonc_test.cpp
  graph/graph_edit_test.cpp
  io/atomic_write_test.cpp
  io/write_faults_test.cpp
  io/bad_input_test.cpp
  io/color_test.cpp
  io/exr_roundtrip_test.cpp
  io/exr_zip_test.cpp
  io/png_encoder_test.cpp
  io/frames_test.cpp
  render/cryptomatte_test.cpp
  render/isolated_import_test.cpp
  render/renderer_test.cpp
  render/smooth_normals_test.cpp
  render/testmodels_render_test.cpp
  render/scene_loader_test.cpp
  app/cli_test.cpp
  app/diff_cli_test.cpp
  app/render_cli_test.cpp
  app/comp_cli_test.cpp
  app/hardening_cli_test.cpp
  app/determinism_cli_test.cpp
  nodes/node_test_support.cpp
  nodes/kernel_simd_test.cpp
  nodes/stencil_test.cpp
  nodes/graph_properties_test.cpp
)
# Tonal Art Maps (src/tam)
target_sources(inkpass_tests PRIVATE
  tam/tam_cache_test.cpp
  tam/tam_folder_test.cpp
  tam/tam_cli_test.cpp
  tam/tam_params_test.cpp
  tam/tam_raster_test.cpp
  tam/tam_test.cpp
)
target_link_libraries(inkpass_tests PRIVATE inkpass_tam)
# inkpass golden (src/golden): metrics, suite files, FLIP, the command.
target_sources(inkpass_tests PRIVATE golden/golden_harness_test.cpp golden/flip_test.cpp)
target_link_libraries(inkpass_tests PRIVATE inkpass_golden)
# inkpass farm (src/farm): scripts, status and the command line without a cluster.
target_sources(inkpass_tests PRIVATE farm/farm_test.cpp)
target_link_libraries(inkpass_tests PRIVATE inkpass_farm)
# inkpass view (src/view): its server through a real HTTP client.
target_sources(inkpass_tests PRIVATE view/view_test.cpp)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
target_link_libraries(inkpass_tests PRIVATE inkpass_view PkgConfig::HTTPLIB)
target_include_directories(inkpass_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# Some tests write files with OpenEXR and OIIO directly, as other tools would.
target_link_libraries(inkpass_tests PRIVATE inkpass_nodes inkpass_graph inkpass_render PkgConfig::HWY inkpass_io inkpass_core GTest::gtest_main
  OpenEXR::OpenEXR OpenImageIO::OpenImageIO inkpass_warnings)
# The node tests: kernels, OpenCV stencils, graphs through the engine.
pkg_check_modules(HWY REQUIRED IMPORTED_TARGET libhwy)
target_link_libraries(inkpass_tests PRIVATE inkpass_nodes PkgConfig::HWY)
target_compile_definitions(inkpass_tests PRIVATE
  INKPASS_BINARY="$<TARGET_FILE:inkpass>"
  INKPASS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(inkpass_tests inkpass)
# A stand-in for inkpass-import-scene that fails in each way a helper can
# (render/isolated_import_test.cpp).
add_executable(isolated_import_fixture render/isolated_import_fixture.cpp)
target_link_libraries(isolated_import_fixture PRIVATE inkpass_assimp_import inkpass_warnings)
add_dependencies(inkpass_tests isolated_import_fixture)
target_compile_definitions(inkpass_tests PRIVATE
  INKPASS_ISOLATED_FIXTURE="$<TARGET_FILE:isolated_import_fixture>")
target_link_libraries(inkpass_tests PRIVATE inkpass_assimp_import)
# One CTest test per GoogleTest suite ("Hatch.*"), listed after each build of the binary
# (cmake/gtest_suites.cmake says why). Tests never share generated TAMs through a user
# cache folder (main.cpp, --tam-cache).
set(INKPASS_SUITES_FILE "${CMAKE_CURRENT_BINARY_DIR}/inkpass_tests_suites.cmake")
add_custom_command(TARGET inkpass_tests POST_BUILD
  COMMAND ${CMAKE_COMMAND} -DTEST_EXECUTABLE=$<TARGET_FILE:inkpass_tests>
          -DCTEST_FILE=${INKPASS_SUITES_FILE} -DWORKING_DIRECTORY=${CMAKE_CURRENT_BINARY_DIR}
          -DTIMEOUT=900 -DENVIRONMENT=INKPASS_TAM_CACHE=off
          -P ${PROJECT_SOURCE_DIR}/cmake/gtest_suites.cmake
  BYPRODUCTS ${INKPASS_SUITES_FILE}
  VERBATIM)
file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/inkpass_tests_include.cmake"
  "if(EXISTS [==[${INKPASS_SUITES_FILE}]==])\n"
  "  include([==[${INKPASS_SUITES_FILE}]==])\n"
  "else()\n"
  "  add_test(inkpass_tests_NOT_BUILT inkpass_tests_NOT_BUILT)\n"
  "endif()\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES
             "${CMAKE_CURRENT_BINARY_DIR}/inkpass_tests_include.cmake")

# The project's goldens (tests/golden/suite.jsonc) through inkpass golden itself, so the
# harness is used every day by the people who wrote it. Warnings (exit 1) pass here: the
# report and the JUnit file show them; a failure (2) or a case that cannot run (3) fails.
add_test(NAME GoldenSuite.AllCases
  COMMAND sh -c "\"$0\" golden run \"$1\" --work \"$2/golden-work\" --jobs 2 --report \"$2/golden-report\" --junit \"$2/golden-junit.xml\"; code=$?; [ $code -le 1 ]"
          $<TARGET_FILE:inkpass> ${PROJECT_SOURCE_DIR}/tests/golden/suite.jsonc ${CMAKE_BINARY_DIR})
set_tests_properties(GoldenSuite.AllCases PROPERTIES TIMEOUT 600 ENVIRONMENT "INKPASS_TAM_CACHE=off" COST 200)

# Goldens are blessed only by a person: the update script refuses to run under CI.
add_test(NAME UpdateGoldens.RefusesToRunUnderCi
  COMMAND ${CMAKE_COMMAND} -E env CI=true ${PROJECT_SOURCE_DIR}/scripts/update-goldens.sh ${CMAKE_BINARY_DIR})
set_tests_properties(UpdateGoldens.RefusesToRunUnderCi PROPERTIES
  PASS_REGULAR_EXPRESSION "refusing to run under CI")

# inkpass view in a real headless Chromium (tests/view/browser_test.py), in the release build
# only: the browser drives the same server code that the View.* tests cover under ASan. It
# skips (77) without chromium, chromium-driver or python3-selenium, except where
# INKPASS_REQUIRE_OPTIONAL_TESTS=1 (CI installs them), where a skip is a failure.
if(NOT INKPASS_SANITIZE)
  add_test(NAME ViewBrowser.EndToEndInHeadlessChromium
    COMMAND sh -c "/usr/bin/python3 \"$0\" --inkpass \"$1\" --source-dir \"$2\" --workdir \"$3\" --screenshot \"$3/page.png\"; rc=$?; if [ $rc -eq 77 ] && [ \"$INKPASS_REQUIRE_OPTIONAL_TESTS\" = 1 ]; then echo 'INKPASS_REQUIRE_OPTIONAL_TESTS=1, but the browser test skipped'; exit 1; fi; exit $rc"
            ${PROJECT_SOURCE_DIR}/tests/view/browser_test.py $<TARGET_FILE:inkpass>
            ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/view-browser-test)
  set_tests_properties(ViewBrowser.EndToEndInHeadlessChromium PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 240 ENVIRONMENT "INKPASS_TAM_CACHE=off" COST 500)

  # inkpass golden's HTML report in the same browser (tests/golden/report_browser_test.py):
  # every image from the report folder, the flip toggle, zoom, no JavaScript error.
  add_test(NAME GoldenReportBrowser.FlipAndZoomInHeadlessChromium
    COMMAND sh -c "/usr/bin/python3 \"$0\" --inkpass \"$1\" --source-dir \"$2\" --workdir \"$3\" --screenshot \"$3/report.png\"; rc=$?; if [ $rc -eq 77 ] && [ \"$INKPASS_REQUIRE_OPTIONAL_TESTS\" = 1 ]; then echo 'INKPASS_REQUIRE_OPTIONAL_TESTS=1, but the report browser test skipped'; exit 1; fi; exit $rc"
            ${PROJECT_SOURCE_DIR}/tests/golden/report_browser_test.py $<TARGET_FILE:inkpass>
            ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/golden-report-browser-test)
  set_tests_properties(GoldenReportBrowser.FlipAndZoomInHeadlessChromium PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 240 COST 300)

  # inkpass's AOV file in Blender 3.4's compositor (tests/blender/blender_test.sh): every
  # layer loads, none is dropped, and the UV pass holds inkpass's UVs. Skips (77) without
  # blender or oiiotool, except under INKPASS_REQUIRE_OPTIONAL_TESTS=1 (CI installs them).
  add_test(NAME Blender.LoadsEveryAovLayer
    COMMAND sh -c "\"$0\" \"$1\" \"$2\" \"$3\"; rc=$?; if [ $rc -eq 77 ] && [ \"$INKPASS_REQUIRE_OPTIONAL_TESTS\" = 1 ]; then echo 'INKPASS_REQUIRE_OPTIONAL_TESTS=1, but the Blender test skipped'; exit 1; fi; exit $rc"
            ${PROJECT_SOURCE_DIR}/tests/blender/blender_test.sh $<TARGET_FILE:inkpass>
            ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/blender-test)
  set_tests_properties(Blender.LoadsEveryAovLayer PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 300 COST 300)

  # inkpass farm on a real single-node Slurm cluster (tests/farm/slurm_test.sh, about 70 s),
  # once, in the release build: it skips (77) without slurm-wlm and munge, except under
  # INKPASS_REQUIRE_OPTIONAL_TESTS=1 (CI installs them). COST: a clean clone's ctest has no
  # timings yet and would start it last, alone, adding its 90 s to the suite's wall time.
  add_test(NAME FarmSlurm.ShotOnASingleNodeCluster
    COMMAND sh -c "\"$0\" \"$1\" \"$2\" \"$3\"; rc=$?; if [ $rc -eq 77 ] && [ \"$INKPASS_REQUIRE_OPTIONAL_TESTS\" = 1 ]; then echo 'INKPASS_REQUIRE_OPTIONAL_TESTS=1, but the Slurm test skipped'; exit 1; fi; exit $rc"
            ${PROJECT_SOURCE_DIR}/tests/farm/slurm_test.sh $<TARGET_FILE:inkpass>
            ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/farm-slurm-test)
  set_tests_properties(FarmSlurm.ShotOnASingleNodeCluster PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 900 LABELS slurm COST 1000)
endif()
