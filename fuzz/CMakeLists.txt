# libFuzzer targets (DSR_FUZZ=ON, clang). tools/fuzz.sh builds them with ASan and UBSan, makes the
# seed corpus from the scenes under scenes/ and runs a timed campaign. fuzz/regression/<target>/ holds
# every input that once failed (and, for gltf, the bombs the memory limits refuse), replayed by
# tools/fuzz.sh --regression and, without sanitizers, by the BadInput and Compare tests.
function(dsr_fuzz_target name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(${name} PRIVATE dsr dsr_build_options)
  # -rdynamic: the image module dsr opens (libdsr_image_io.so) is instrumented too, and finds the
  # coverage and sanitizer callbacks in the program.
  target_link_options(${name} PRIVATE -fsanitize=fuzzer -rdynamic)
endfunction()

dsr_fuzz_target(fuzz_gltf fuzz_gltf.cpp)
dsr_fuzz_target(fuzz_exr fuzz_exr.cpp)

add_executable(pack_glb pack_glb.cpp)
target_link_libraries(pack_glb PRIVATE dsr_build_options nlohmann_json::nlohmann_json)
target_include_directories(pack_glb PRIVATE ${PROJECT_SOURCE_DIR}/tests)
