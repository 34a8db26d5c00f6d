# racetick tests. Layout mirrors the headers: tests/<area>/test_<one_thing>.cpp, one executable per
# area, each Catch2 test case registered as its own ctest test. An area that needs more (fixtures,
# compile-fail checks, child processes) adds tests/<area>/extra.cmake.

find_package(Catch2 REQUIRED)
include(Catch)

# Catch2 v2 (Debian 12) and v3 both work; the shim header picks the right includes.
add_library(racetick_test_main OBJECT support/catch_main.cpp)
target_link_libraries(racetick_test_main PUBLIC racetick::racetick)
if(Catch2_VERSION VERSION_GREATER_EQUAL 3)
  target_link_libraries(racetick_test_main PUBLIC Catch2::Catch2WithMain)
  target_compile_definitions(racetick_test_main PUBLIC RACETICK_CATCH2_V3=1)
else()
  target_link_libraries(racetick_test_main PUBLIC Catch2::Catch2)
endif()
target_include_directories(racetick_test_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
racetick_strict_warnings(racetick_test_main)

set(RACETICK_TEST_OUTPUT_DIR "${CMAKE_CURRENT_BINARY_DIR}/output")
file(MAKE_DIRECTORY ${RACETICK_TEST_OUTPUT_DIR})

# racetick_add_area_tests(<area>): tests/<area>/test_*.cpp become one executable, test_<area>. One
# executable per area (not per file) because the build is the cost of the suite: the test files of an
# area share their heavy headers, and with RACETICK_UNITY_BUILD (default ON) they are compiled as one
# translation unit. Test names are "<area>/<test case>"; the ctest label is the area.
set(RACETICK_TEST_AREAS "" CACHE STRING "The test areas to build (a ;-list of tests/ folders; empty: all)")

function(racetick_add_area_tests area)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/test_*.cpp)
  list(SORT sources)
  if(NOT sources)
    return()
  endif()
  set(target test_${area})
  racetick_add_executable(${target} ${sources})
  target_link_libraries(${target} PRIVATE racetick_test_main)
  target_compile_definitions(${target} PRIVATE
    RACETICK_TEST_OUTPUT_DIR="${RACETICK_TEST_OUTPUT_DIR}"
    RACETICK_PROJECT_VERSION="${PROJECT_VERSION}")
  catch_discover_tests(${target} TEST_PREFIX "${area}/" PROPERTIES LABELS ${area}
    WORKING_DIRECTORY ${RACETICK_TEST_OUTPUT_DIR})
endfunction()

file(GLOB area_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT area_dirs)
set(racetick_test_areas "")
foreach(dir IN LISTS area_dirs)
  get_filename_component(area ${dir} NAME)
  # realtime/ interposes malloc to count allocations: the sanitizers own malloc, so it is not built
  # under them.
  set(racetick_sanitized OFF)
  if(CMAKE_CXX_FLAGS MATCHES "-fsanitize")
    set(racetick_sanitized ON)
  endif()
  if(IS_DIRECTORY ${dir} AND NOT area STREQUAL "support"
     AND NOT (area STREQUAL "realtime" AND racetick_sanitized)
     AND (NOT RACETICK_TEST_AREAS OR area IN_LIST RACETICK_TEST_AREAS))
    racetick_add_area_tests(${area})
    list(APPEND racetick_test_areas ${area})
  endif()
endforeach()

file(GLOB extra_cmake CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/extra.cmake)
list(SORT extra_cmake)
foreach(extra IN LISTS extra_cmake)
  get_filename_component(area ${extra} DIRECTORY)
  get_filename_component(area ${area} NAME)
  if(area IN_LIST racetick_test_areas OR NOT RACETICK_TEST_AREAS)
    include(${extra})
  endif()
endforeach()
