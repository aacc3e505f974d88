find_package(GTest REQUIRED)
include(GoogleTest)

add_library(dsr_test_util INTERFACE)
target_include_directories(dsr_test_util INTERFACE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(dsr_test_util INTERFACE
  DSR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DSR_CLI="$<TARGET_FILE:dsr_cli>"
  DSR_GEN="$<TARGET_FILE:dsr-gen>")
target_link_libraries(dsr_test_util INTERFACE dsr dsr_scene_gen dsr_build_options GTest::gtest_main TBB::tbb
  OpenEXR::OpenEXR nlohmann_json::nlohmann_json TinyGLTF::TinyGLTF)

function(dsr_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE dsr_test_util)
  add_dependencies(${name} dsr_cli dsr-gen)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

dsr_test(raster_rules_test geometry/raster_rules_test.cpp)
dsr_test(interpolation_test geometry/interpolation_test.cpp)
dsr_test(clip_test geometry/clip_test.cpp)
dsr_test(depth_pass_test geometry/depth_pass_test.cpp)
dsr_test(shadow_map_test shadowmap/shadow_map_test.cpp)
dsr_test(moment_map_test shadowmap/moment_map_test.cpp)
dsr_test(load_gltf_test scene/load_gltf_test.cpp)
target_link_libraries(load_gltf_test PRIVATE PkgConfig::OpenImageIO)
dsr_test(bad_input_test scene/bad_input_test.cpp)
target_link_libraries(bad_input_test PRIVATE PkgConfig::OpenImageIO)
dsr_test(tangents_test scene/tangents_test.cpp)
dsr_test(hostile_files_test scene/hostile_files_test.cpp)
dsr_test(texture_test texture/texture_test.cpp)
dsr_test(camera_test camera/camera_test.cpp)
dsr_test(exr_output_test output/exr_output_test.cpp)
dsr_test(exr_image_test output/exr_image_test.cpp)
dsr_test(full_disk_test output/full_disk_test.cpp)
dsr_test(counters_test output/counters_test.cpp)
dsr_test(render_test app/render_test.cpp)
dsr_test(batch_test app/batch_test.cpp)
dsr_test(setup_test app/setup_test.cpp)
if(NOT DSR_SANITIZE) # as the program: a sanitized build keeps the sanitizer's allocator
  dsr_test(allocation_test app/allocation_test.cpp ${PROJECT_SOURCE_DIR}/src/app/huge_page_new.cpp)
endif()
target_link_libraries(setup_test PRIVATE PkgConfig::OpenImageIO)
dsr_test(shading_test shading/shading_test.cpp)
dsr_test(lighting_test lighting/lighting_test.cpp)
target_link_libraries(lighting_test PRIVATE hwy::hwy)
dsr_test(shade_kernel_test lighting/shade_kernel_test.cpp)
target_link_libraries(shade_kernel_test PRIVATE hwy::hwy)
dsr_test(shadows_test raytrace/shadows_test.cpp)
target_link_libraries(shadows_test PRIVATE hwy::hwy)
dsr_test(validate_test validate/validate_test.cpp)
dsr_test(compare_test compare/compare_test.cpp)
target_link_libraries(compare_test PRIVATE PkgConfig::OpenImageIO)
dsr_test(verdict_test compare/verdict_test.cpp)
dsr_test(gpu_fixtures_test compare/gpu_fixtures_test.cpp)
dsr_test(html_report_test compare/html_report_test.cpp)
target_link_libraries(verdict_test PRIVATE PkgConfig::OpenImageIO)
dsr_test(sampling_test render/sampling_test.cpp)
dsr_test(thread_arena_test util/thread_arena_test.cpp)
dsr_test(numerical_stress_test render/numerical_stress_test.cpp)
dsr_test(fast_settings_test render/fast_settings_test.cpp)
# Images pinned by SHA-256 (OpenSSL's libcrypto), blessed by tools/bless-hashes.
find_package(OpenSSL REQUIRED)
dsr_test(pinned_images_test render/pinned_images_test.cpp)
target_link_libraries(pinned_images_test PRIVATE OpenSSL::Crypto)
dsr_test(transparency_test transparency/transparency_test.cpp)
target_link_libraries(transparency_test PRIVATE PkgConfig::OpenImageIO)

# find_package(dsr) from another project, against an install of this build.
add_test(NAME InstalledPackage.FindPackageAndLink
  COMMAND ${CMAKE_COMMAND} -D BUILD_DIR=${PROJECT_BINARY_DIR} -D SOURCE_DIR=${PROJECT_SOURCE_DIR} -D CTEST=${CMAKE_CTEST_COMMAND}
          -D WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_test -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run.cmake)
set_tests_properties(InstalledPackage.FindPackageAndLink PROPERTIES TIMEOUT 600)

# The documentation: docs/cli.md against --help, the docs' code blocks against docs/examples/,
# their shell blocks run; and the library guide's shading example, compiled as written.
dsr_test(docs_test docs/docs_test.cpp)
dsr_test(ggx_port_example ${PROJECT_SOURCE_DIR}/docs/examples/ggx_port_test.cpp)
dsr_test(post_test post/post_test.cpp)
dsr_test(ao_test ao/ao_test.cpp)
