cmake_minimum_required(VERSION 3.22)
project(dsr VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(DSR_BUILD_TESTS "Build the GoogleTest suite" ON)
option(DSR_BUILD_BENCH "Build the Google Benchmark programs in bench/" ON)
# x86-64-v3 (AVX2, FMA, BMI2) runs on every machine dsr targets; SIMD beyond it is dispatched at run time.
set(DSR_ARCH_FLAGS "-march=x86-64-v3" CACHE STRING "Architecture baseline flags")
# Sanitizers for every target, e.g. -DDSR_SANITIZE=address,undefined (tools/sanitize.sh runs the suite so).
set(DSR_SANITIZE "" CACHE STRING "Comma-separated -fsanitize= list for every target (empty: none)")
# Fills every plane element resize() leaves unwritten with 0xA5 bytes, so that reading one changes
# an image (the pinned hashes, determinism tests) instead of reading a fresh page's zero.
option(DSR_POISON_PLANES "Fill unwritten plane elements with a pattern (test builds; tools/sanitize.sh)" OFF)
if(DSR_POISON_PLANES)
  add_compile_definitions(DSR_POISON_PLANES)
endif()
# libFuzzer targets in fuzz/ (clang only; tools/fuzz.sh builds and runs them).
option(DSR_FUZZ "Build the libFuzzer targets in fuzz/ (needs clang)" OFF)
if(DSR_SANITIZE)
  # Undefined behaviour stops the program, so that a test or fuzz run fails on it.
  add_compile_options(-fsanitize=${DSR_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${DSR_SANITIZE})
endif()
if(DSR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DSR_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

include(GNUInstallDirs)
# libdsr_image_io.so, the module dsr opens when a job needs OpenImageIO (src/image_io/image_io.hpp),
# is found through the run path: the build tree's lib/ for every program built here, and the
# installed lib/dsr for the installed dsr and for programs linking the installed library.
set(DSR_MODULE_DIR ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_BUILD_RPATH ${DSR_MODULE_DIR})
set(DSR_INSTALL_MODULE_DIR ${CMAKE_INSTALL_LIBDIR}/dsr)

include(cmake/DsrDependencies.cmake)
find_package(CLI11 REQUIRED)

add_library(dsr_build_options INTERFACE)
# -fno-math-errno and -fno-trapping-math change no result (dsr reads neither errno nor the
# floating-point exception flags); they let the compiler vectorize loops with sqrt and selects.
target_compile_options(dsr_build_options INTERFACE -Wall -Wextra -ffp-contract=off -fno-math-errno -fno-trapping-math ${DSR_ARCH_FLAGS})
# Highway targets below the x86-64-v3 baseline could never run, and would differ in their last bits
# (no FMA); the lighting kernel is compiled for AVX2 and AVX-512 only.
target_compile_definitions(dsr_build_options INTERFACE "HWY_DISABLED_TARGETS=(HWY_SSSE3|HWY_SSE4)")
# GCC leaves small GLM operators (mat4 * vec4) out of line in the per-pixel loops, and the call
# then stalls on store forwarding; inlining changes no result (-ffp-contract=off).
target_compile_definitions(dsr_build_options INTERFACE GLM_FORCE_INLINE)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # GCC 12 reports std::string concatenation as overlapping memcpy at -O3 (GCC bug 105651).
  target_compile_options(dsr_build_options INTERFACE -Wno-restrict)
endif()

add_library(dsr
  src/image_io/image_io.cpp
  src/limits/limits.cpp
  src/limits/json_depth.cpp
  src/scene/scene.cpp
  src/scene/load_gltf.cpp
  src/scene/file_access.cpp
  src/scene/accessor.cpp
  src/scene/image_decode.cpp
  src/scene/scene_info.cpp
  src/scene/tangents.cpp
  src/camera/camera.cpp
  src/texture/texture.cpp
  src/gbuffer/gbuffer.cpp
  src/gbuffer/plane.cpp
  src/shadowmap/moment_maps.cpp
  src/shadowmap/shadow_maps.cpp
  src/geometry/setup.cpp
  src/geometry/clip.cpp
  src/geometry/resolve.cpp
  src/geometry/geometry_pass.cpp
  src/surface/surface_writer.cpp
  src/output/exr_writer.cpp
  src/output/exr_image.cpp
  src/output/exr_chunks.cpp
  src/output/png_preview.cpp
  src/output/display.cpp
  src/output/stats.cpp
  src/util/clock.cpp
  src/output/atomic_file.cpp
  src/output/output_paths.cpp
  src/lighting/lights.cpp
  src/lighting/light_culling.cpp
  src/lighting/lighting_pass.cpp
  src/lighting/shade_kernel.cpp
  src/lighting/cull_kernel.cpp
  src/raytrace/ray_scene.cpp
  src/validate/validate.cpp
  src/compare/compare.cpp
  src/compare/compare_image.cpp
  src/compare/image_planes.cpp
  src/compare/edge_mask.cpp
  src/compare/heatmap.cpp
  src/compare/html_report.cpp
  src/render/render.cpp
  src/render/sampling.cpp
  src/transparency/fragments.cpp
  src/transparency/forward_pass.cpp
  src/ao/ao_error.cpp
  src/ao/bilateral_blur.cpp
  src/ao/crytek_ssao.cpp
  src/ao/gtao.cpp
  src/ao/hbao.cpp
  src/ao/hbao_2008.cpp
  src/ao/multibounce.cpp
  src/ao/ray_traced_ao.cpp
  src/ao/screen_space_ao.cpp
  src/post/exposure.cpp
  src/post/tone_map.cpp
  src/post/bloom.cpp
  src/post/fxaa.cpp
  src/post/edge_blur.cpp
  src/post/post_chain.cpp
)
add_library(dsr::dsr ALIAS dsr)
# The compare report's page, embedded as a string (src/compare/report_page.html stays a plain HTML
# file to edit and lint).
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/src/compare/report_page.html DSR_REPORT_PAGE)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/generated/compare/report_page.hpp
  "// Generated from src/compare/report_page.html by CMakeLists.txt.\n#pragma once\nnamespace dsr {\n"
  "inline constexpr const char *kReportPage = R\"dsrpage(${DSR_REPORT_PAGE})dsrpage\";\n}\n")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/compare/report_page.html)
target_include_directories(dsr PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_include_directories(dsr PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(dsr PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(dsr PRIVATE DSR_VERSION="${PROJECT_VERSION}")
if(DSR_SANITIZE)
  # A sanitized static library needs the sanitizer runtime wherever it is linked, installed copies too.
  target_link_options(dsr INTERFACE -fsanitize=${DSR_SANITIZE})
endif()
target_link_libraries(dsr
  PUBLIC glm::glm
  PRIVATE $<BUILD_INTERFACE:dsr_build_options> TBB::tbb hwy::hwy embree OpenEXR::OpenEXR OpenEXR::OpenEXRCore
          PkgConfig::libdeflate TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
target_link_options(dsr INTERFACE "$<INSTALL_INTERFACE:LINKER:-rpath,$<INSTALL_PREFIX>/${DSR_INSTALL_MODULE_DIR}>")

add_library(dsr_image_io MODULE src/image_io/oiio_module.cpp src/compare/image_planes.cpp src/limits/limits.cpp)
set_target_properties(dsr_image_io PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${DSR_MODULE_DIR})
target_include_directories(dsr_image_io PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dsr_image_io PRIVATE dsr_build_options glm::glm PkgConfig::OpenImageIO)
add_dependencies(dsr dsr_image_io)

add_executable(dsr_cli src/app/main.cpp src/app/info_command.cpp src/app/render_command.cpp
  src/app/render_options.cpp src/app/validate_command.cpp src/app/compare_command.cpp
  src/app/batch_command.cpp src/app/post_command.cpp src/app/post_options.cpp)
# The program's allocation functions (huge pages for large allocations); a sanitized build keeps
# the sanitizer's own, which check that each delete matches its new.
if(NOT DSR_SANITIZE)
  target_sources(dsr_cli PRIVATE src/app/huge_page_new.cpp)
endif()
set_target_properties(dsr_cli PROPERTIES OUTPUT_NAME dsr)
target_include_directories(dsr_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(dsr_cli PRIVATE dsr dsr_build_options nlohmann_json::nlohmann_json)
target_link_libraries(dsr_cli PRIVATE CLI11::CLI11 OpenEXR::OpenEXR)
file(RELATIVE_PATH DSR_BIN_TO_MODULES /${CMAKE_INSTALL_BINDIR} /${DSR_INSTALL_MODULE_DIR})
set_target_properties(dsr_cli PROPERTIES INSTALL_RPATH "$ORIGIN/${DSR_BIN_TO_MODULES}")

add_library(dsr_scene_gen STATIC tools/scene_gen/scene_gen.cpp)
target_include_directories(dsr_scene_gen PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/tools)
target_link_libraries(dsr_scene_gen PUBLIC glm::glm PRIVATE dsr_build_options nlohmann_json::nlohmann_json)
add_executable(dsr-gen tools/dsr_gen.cpp)
target_link_libraries(dsr-gen PRIVATE dsr_scene_gen dsr_build_options CLI11::CLI11)

install(TARGETS dsr dsr_cli EXPORT dsrTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS dsr-gen RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS dsr_image_io LIBRARY DESTINATION ${DSR_INSTALL_MODULE_DIR})
install(DIRECTORY include/dsr DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT dsrTargets NAMESPACE dsr:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dsr)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/dsrConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/dsrConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dsr)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/dsrConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dsrConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/dsrConfigVersion.cmake
  cmake/DsrDependencies.cmake cmake/DsrImageTest.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dsr)
include(cmake/DsrImageTest.cmake)

if(DSR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DSR_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(DSR_FUZZ)
  add_subdirectory(fuzz)
endif()
