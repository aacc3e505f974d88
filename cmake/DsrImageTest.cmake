# dsr_add_image_test(<name> <test.exr> <ref.exr>
#                    [MAX_ABS <x>] [MAX_REL <x>] [RMSE <x>] [ALLOW_PIXELS <n>|<p>%] [REL_FLOOR <x>]
#                    [CHANNELS <R,G,B,...>] [MAP <TEST=REF>...] [IGNORE_EDGES]
#                    [REPORT <file.json>] [HEATMAP <file.png|exr>])
#
# Registers a CTest that runs `dsr compare <test.exr> <ref.exr>` with these options; it fails
# when a tolerance is exceeded (exit 1) or a file or channel is missing (exit 2). For a GPU
# renderer's own test suite: render TEST with the GPU, keep REF from `dsr render`.
#
# The dsr executable is the imported dsr::dsr_cli of an installed package (find_package(dsr)),
# the dsr_cli target inside dsr's own build, or DSR_EXECUTABLE when set.
function(dsr_add_image_test name test ref)
  cmake_parse_arguments(PARSE_ARGV 3 arg "IGNORE_EDGES"
    "MAX_ABS;MAX_REL;RMSE;ALLOW_PIXELS;REL_FLOOR;CHANNELS;REPORT;HEATMAP" "MAP")
  if(arg_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "dsr_add_image_test(${name}): unknown arguments ${arg_UNPARSED_ARGUMENTS}")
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
  foreach(opt MAX_ABS MAX_REL RMSE ALLOW_PIXELS REL_FLOOR CHANNELS REPORT HEATMAP)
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
  add_test(NAME ${name} COMMAND ${exe} compare ${test} ${ref} ${options})
endfunction()
