# Installs dsr into a fresh prefix, then configures, builds and runs a consumer project that uses
# find_package(dsr), links dsr::dsr and registers image tests with dsr_add_image_test. The installed
# dsr writes a PNG, so it finds its image module in the install (lib/dsr), not in the build tree.
#   -D BUILD_DIR=... -D SOURCE_DIR=... -D WORK_DIR=...
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}/consumer")
# The consumer is docs/examples/, so the library guide's examples are the ones built and run here.
foreach(file CMakeLists.txt render_scene.cpp)
  configure_file("${SOURCE_DIR}/docs/examples/${file}" "${WORK_DIR}/consumer/${file}" COPYONLY)
endforeach()
set(scene "${SOURCE_DIR}/scenes/default/room.gltf")
set(dsr "${WORK_DIR}/prefix/bin/dsr")
foreach(step
    "${CMAKE_COMMAND};--install;${BUILD_DIR};--prefix;${WORK_DIR}/prefix"
    "${dsr};render;${scene};--camera;view;--width;64;--height;48;--aov;id;-o;${WORK_DIR}/ref.exr;--png;${WORK_DIR}/ref.png"
    "${dsr};render;${scene};--camera;view;--width;64;--height;48;--aov;id;--shadows;none;-o;${WORK_DIR}/other.exr"
    "${CMAKE_COMMAND};-S;${WORK_DIR}/consumer;-B;${WORK_DIR}/build;-DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix;-DREFERENCE=${WORK_DIR}/ref.exr;-DUNSHADOWED=${WORK_DIR}/other.exr"
    "${CMAKE_COMMAND};--build;${WORK_DIR}/build"
    "${WORK_DIR}/build/render_scene;${scene};${WORK_DIR}/library.exr"
    "${CTEST};--test-dir;${WORK_DIR}/build;--output-on-failure")
  execute_process(COMMAND ${step} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "step failed (${rc}): ${step}\n${out}\n${err}")
  endif()
endforeach()
message(STATUS "installed dsr package found and used: ${out}")
