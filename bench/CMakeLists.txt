find_package(benchmark REQUIRED)
add_executable(geometry_pass_bench geometry_pass_bench.cpp)
target_link_libraries(geometry_pass_bench PRIVATE dsr dsr_scene_gen dsr_build_options benchmark::benchmark TBB::tbb)
target_compile_definitions(geometry_pass_bench PRIVATE DSR_DEFAULT_SCENES_DIR="${PROJECT_SOURCE_DIR}/../shared/scenes")

add_executable(shading_bench shading_bench.cpp)
target_link_libraries(shading_bench PRIVATE dsr dsr_scene_gen dsr_build_options benchmark::benchmark TBB::tbb)
target_compile_definitions(shading_bench PRIVATE DSR_DEFAULT_SCENES_DIR="${PROJECT_SOURCE_DIR}/../shared/scenes")

add_executable(shadow_bench shadow_bench.cpp)
target_link_libraries(shadow_bench PRIVATE dsr dsr_scene_gen dsr_build_options benchmark::benchmark TBB::tbb)
target_compile_definitions(shadow_bench PRIVATE DSR_DEFAULT_SCENES_DIR="${PROJECT_SOURCE_DIR}/../shared/scenes")

add_executable(transparency_bench transparency_bench.cpp)
target_link_libraries(transparency_bench PRIVATE dsr dsr_scene_gen dsr_build_options benchmark::benchmark TBB::tbb)
target_compile_definitions(transparency_bench PRIVATE DSR_DEFAULT_SCENES_DIR="${PROJECT_SOURCE_DIR}/../shared/scenes")
