# The kill -9 test starts a child that logs until it is killed: built here, its path handed over.
racetick_add_executable(log_crash_child ${CMAKE_CURRENT_SOURCE_DIR}/log/crash_child.cpp)
target_include_directories(log_crash_child PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(log_crash_child PRIVATE RACETICK_TEST_OUTPUT_DIR="${RACETICK_TEST_OUTPUT_DIR}")
if(TARGET test_log)
  add_dependencies(test_log log_crash_child)
  target_compile_definitions(test_log PRIVATE RACETICK_LOG_CRASH_CHILD="$<TARGET_FILE:log_crash_child>")
endif()
