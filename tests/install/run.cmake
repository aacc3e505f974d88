# Installs dsr into a fresh prefix, then configures, builds and runs a consumer project that uses
# find_package(dsr) and links dsr::dsr.  -D BUILD_DIR=... -D SOURCE_DIR=... -D WORK_DIR=...
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}/consumer")
configure_file("${SOURCE_DIR}/tests/install/consumer_CMakeLists.txt" "${WORK_DIR}/consumer/CMakeLists.txt" COPYONLY)
configure_file("${SOURCE_DIR}/tests/install/consumer_main.cpp" "${WORK_DIR}/consumer/consumer_main.cpp" COPYONLY)
foreach(step
    "${CMAKE_COMMAND};--install;${BUILD_DIR};--prefix;${WORK_DIR}/prefix"
    "${CMAKE_COMMAND};-S;${WORK_DIR}/consumer;-B;${WORK_DIR}/build;-DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix"
    "${CMAKE_COMMAND};--build;${WORK_DIR}/build"
    "${WORK_DIR}/build/consumer;${SOURCE_DIR}/scenes/default/room.gltf")
  execute_process(COMMAND ${step} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "step failed (${rc}): ${step}\n${out}\n${err}")
  endif()
endforeach()
message(STATUS "installed dsr package found and used: ${out}")
