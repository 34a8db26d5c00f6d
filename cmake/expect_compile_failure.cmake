# cmake -DCOMPILER=... -DSOURCE=... -DINCLUDES=a;b -DSYSTEM_INCLUDES=c -P expect_compile_failure.cmake
# Passes when SOURCE compiles without RACETICK_COMPILE_FAIL and fails with it, the diagnostics
# matching the regex after `// expect:` on the file's first line.
file(STRINGS ${SOURCE} first_line LIMIT_COUNT 1)
string(REGEX REPLACE "^// expect: " "" expected "${first_line}")
if(expected STREQUAL first_line)
  message(FATAL_ERROR "${SOURCE}: first line must be `// expect: <regex>`")
endif()
set(flags -std=c++20 -fsyntax-only)
foreach(dir IN LISTS INCLUDES)
  list(APPEND flags -I${dir})
endforeach()
foreach(dir IN LISTS SYSTEM_INCLUDES)
  list(APPEND flags -isystem ${dir})
endforeach()

execute_process(COMMAND ${COMPILER} ${flags} ${SOURCE}
  RESULT_VARIABLE control_rc OUTPUT_VARIABLE control_out ERROR_VARIABLE control_out)
if(NOT control_rc EQUAL 0)
  message(FATAL_ERROR "control build of ${SOURCE} failed, so the check proves nothing:\n${control_out}")
endif()

execute_process(COMMAND ${COMPILER} ${flags} -DRACETICK_COMPILE_FAIL ${SOURCE}
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
if(rc EQUAL 0)
  message(FATAL_ERROR "${SOURCE} compiled with RACETICK_COMPILE_FAIL; it must be rejected")
endif()
string(REPLACE "\n" " " out_one_line "${out}")
if(NOT out_one_line MATCHES "${expected}")
  message(FATAL_ERROR "${SOURCE} failed, but without the expected message `${expected}`:\n${out}")
endif()
message(STATUS "rejected as expected: ${expected}")
