# A project of your own that uses an installed dsr (docs/library.md). tests/install/run.cmake
# configures, builds and runs it against an install of the build under test.
cmake_minimum_required(VERSION 3.22)
project(dsr_examples CXX)
set(CMAKE_CXX_STANDARD 20)

find_package(dsr REQUIRED)
add_executable(render_scene render_scene.cpp)
target_link_libraries(render_scene PRIVATE dsr::dsr)

# Image tests: each runs the installed `dsr compare` with the tolerances given. A right image must
# pass and a wrong one must fail; a test with no tolerance is refused, since it could not fail.
enable_testing()
dsr_add_image_test(reference_matches_itself "${REFERENCE}" "${REFERENCE}" MAX_ABS 0 CHANNELS R,G,B)
dsr_add_image_test(unshadowed_image_fails "${UNSHADOWED}" "${REFERENCE}" MAX_ABS 1e-6 IGNORE_EDGES)
set_tests_properties(unshadowed_image_fails PROPERTIES WILL_FAIL TRUE)
