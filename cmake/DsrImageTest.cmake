# dsr_add_image_test(<name> <test> <ref>
#                    [MAX_ABS <x>] [MAX_REL <x>] [RMSE <x>] [MAX_CODES <n>] [ALLOW_PIXELS <n>|<p>%]
#                    [REL_FLOOR <x>] [SHIFT_TOLERANCE <n>] [DISPLAY linear|srgb|gamma2.2] [BITS 8|10|16]
#                    [CHANNELS <R,G,B,...>] [MAP <TEST=REF>...] [IGNORE_EDGES | IGNORE_TRIANGLE_EDGES]
#                    [EDGE_DEPTH <x>] [MIN_COMPARED <p>%] [ALL_PIXELS]
#                    [REPORT <file.json>] [HEATMAP <file.png|exr>])
#
# Registers a CTest that runs `dsr compare <test> <ref>` with these options; it fails when a
# tolerance is exceeded or too few pixels were compared (exit 1) or a file or channel is missing
# (exit 2). At least one tolerance (MAX_ABS, MAX_REL, RMSE or MAX_CODES) is required: a compare
# without one checks nothing, and a test that cannot fail is no test. For a GPU renderer's own
# test suite: render TEST with the GPU, keep REF from `dsr render`.
#
# The dsr executable is the imported dsr::dsr_cli of an installed package (find_package(dsr)),
# the dsr_cli target inside dsr's own build, or DSR_EXECUTABLE when set.
function(dsr_add_image_test name test ref)
  cmake_parse_arguments(PARSE_ARGV 3 arg "IGNORE_EDGES;IGNORE_TRIANGLE_EDGES;ALL_PIXELS"
    "MAX_ABS;MAX_REL;RMSE;MAX_CODES;ALLOW_PIXELS;REL_FLOOR;SHIFT_TOLERANCE;DISPLAY;BITS;CHANNELS;EDGE_DEPTH;MIN_COMPARED;REPORT;HEATMAP"
    "MAP")
  if(arg_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "dsr_add_image_test(${name}): unknown arguments ${arg_UNPARSED_ARGUMENTS}")
  endif()
  if(NOT DEFINED arg_MAX_ABS AND NOT DEFINED arg_MAX_REL AND NOT DEFINED arg_RMSE AND NOT DEFINED arg_MAX_CODES)
    message(FATAL_ERROR "dsr_add_image_test(${name}): no tolerance (MAX_ABS, MAX_REL, RMSE or MAX_CODES): "
                        "the test would check nothing")
  endif()
  if(arg_IGNORE_EDGES AND arg_IGNORE_TRIANGLE_EDGES)
    message(FATAL_ERROR "dsr_add_image_test(${name}): IGNORE_EDGES or IGNORE_TRIANGLE_EDGES, not both")
  endif()
  if(DSR_EXECUTABLE)
    set(exe "${DSR_EXECUTABLE}")
  elseif(TARGET dsr::dsr_cli)
    set(exe "$<TARGET_FILE:dsr::dsr_cli>")
  elseif(TARGET dsr_cli)
    set(exe "$<TARGET_FILE:dsr_cli>")
  else()
    message(FATAL_ERROR "dsr_add_image_test(${name}): no dsr executable (find_package(dsr) or set DSR_EXECUTABLE)")
  endif()
  set(options)
  foreach(opt MAX_ABS MAX_REL RMSE MAX_CODES ALLOW_PIXELS REL_FLOOR SHIFT_TOLERANCE DISPLAY BITS CHANNELS EDGE_DEPTH
              MIN_COMPARED REPORT HEATMAP)
    if(DEFINED arg_${opt})
      string(TOLOWER "${opt}" flag)
      string(REPLACE "_" "-" flag "${flag}")
      list(APPEND options "--${flag}" "${arg_${opt}}")
    endif()
  endforeach()
  foreach(m IN LISTS arg_MAP)
    list(APPEND options --map "${m}")
  endforeach()
  if(arg_IGNORE_EDGES)
    list(APPEND options --ignore-edges)
  endif()
  if(arg_IGNORE_TRIANGLE_EDGES)
    list(APPEND options --ignore-edges=triangles)
  endif()
  if(arg_ALL_PIXELS)
    list(APPEND options --all-pixels)
  endif()
  add_test(NAME ${name} COMMAND ${exe} compare ${test} ${ref} ${options})
endfunction()
