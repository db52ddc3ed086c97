# Helpers of the checks of prescient-eval's leave-one-out choices.
# micro_units(VALUE OUT): OUT = VALUE (a non-negative decimal such as 2.85926) in units of 1e-6,
# as an integer: CMake's math() is integer-only. Fails on any other number format.
function(micro_units v outvar)
  string(REGEX MATCH "^([0-9]+)\\.?([0-9]*)$" ok "${v}")
  if(NOT ok)
    message(FATAL_ERROR "unexpected number format '${v}'")
  endif()
  set(int "${CMAKE_MATCH_1}")
  string(SUBSTRING "${CMAKE_MATCH_2}000000" 0 6 frac)
  string(REGEX MATCH "[1-9][0-9]*$" frac "${frac}")  # no leading zeros (math() would read octal)
  if(frac STREQUAL "")
    set(frac 0)
  endif()
  math(EXPR u "${int} * 1000000 + ${frac}")
  set(${outvar} ${u} PARENT_SCOPE)
endfunction()

# smallest_candidate(JSON SEL OUT CUT...): OUT = the SEL value of the candidate in JSON's
# SEL_selection whose sum of the CUT figures (e.g. recognition quarter half) is smallest, the
# first on a tie: the rule of prescient-eval's leave-one-out choices.
function(smallest_candidate json sel outvar)
  string(JSON n LENGTH "${json}" ${sel}_selection)
  set(best "")
  math(EXPR last "${n} - 1")
  foreach(i RANGE ${last})
    set(score 0)
    foreach(cut ${ARGN})
      string(JSON x GET "${json}" ${sel}_selection ${i} ${cut})
      micro_units("${x}" u)
      math(EXPR score "${score} + ${u}")
    endforeach()
    if(best STREQUAL "" OR score LESS best)
      set(best ${score})
      string(JSON best_value GET "${json}" ${sel}_selection ${i} ${sel})
    endif()
  endforeach()
  set(${outvar} ${best_value} PARENT_SCOPE)
endfunction()
