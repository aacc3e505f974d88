find_package(benchmark REQUIRED)

function(dsr_bench name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE dsr dsr_scene_gen dsr_build_options benchmark::benchmark TBB::tbb)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(${name} PRIVATE DSR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endfunction()

dsr_bench(geometry_pass_bench)
dsr_bench(shading_bench)
dsr_bench(shadow_bench)
dsr_bench(transparency_bench)
dsr_bench(post_bench)

# Not a Google Benchmark program: a driver that times a grid of settings and measures their error.
add_executable(time_vs_error time_vs_error.cpp)
target_link_libraries(time_vs_error PRIVATE dsr dsr_scene_gen dsr_build_options CLI11::CLI11 PkgConfig::OpenImageIO TBB::tbb)
target_include_directories(time_vs_error PRIVATE ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(time_vs_error PRIVATE DSR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
