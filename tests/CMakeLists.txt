# racetick tests. Layout mirrors the headers: tests/<area>/test_<one_thing>.cpp, one executable per
# file, each Catch2 test case registered as its own ctest test. An area that needs more (fixtures,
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

# racetick_add_test(<source>): builds tests/<area>/test_<thing>.cpp as test_<area>_<thing>.
function(racetick_add_test source)
  get_filename_component(area ${source} DIRECTORY)
  get_filename_component(area ${area} NAME)
  get_filename_component(stem ${source} NAME_WE)
  string(REGEX REPLACE "^test_" "" thing ${stem})
  set(target test_${area}_${thing})
  racetick_add_executable(${target} ${source})
  target_link_libraries(${target} PRIVATE racetick_test_main)
  target_compile_definitions(${target} PRIVATE
    RACETICK_TEST_OUTPUT_DIR="${RACETICK_TEST_OUTPUT_DIR}"
    RACETICK_PROJECT_VERSION="${PROJECT_VERSION}")
  catch_discover_tests(${target} TEST_PREFIX "${area}/" PROPERTIES LABELS ${area}
    WORKING_DIRECTORY ${RACETICK_TEST_OUTPUT_DIR})
  set(RACETICK_LAST_TEST_TARGET ${target} PARENT_SCOPE)
endfunction()

file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/test_*.cpp)
list(SORT test_sources)
foreach(source IN LISTS test_sources)
  racetick_add_test(${source})
endforeach()

file(GLOB extra_cmake CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/extra.cmake)
list(SORT extra_cmake)
foreach(extra IN LISTS extra_cmake)
  include(${extra})
endforeach()
