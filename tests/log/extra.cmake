# The kill -9 test starts a child that logs until it is killed: built here, its path handed over.
racetick_add_executable(log_crash_child ${CMAKE_CURRENT_SOURCE_DIR}/log/crash_child.cpp)
target_include_directories(log_crash_child PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(log_crash_child PRIVATE RACETICK_TEST_OUTPUT_DIR="${RACETICK_TEST_OUTPUT_DIR}")
if(TARGET test_log)
  add_dependencies(test_log log_crash_child)
  target_compile_definitions(test_log PRIVATE RACETICK_LOG_CRASH_CHILD="$<TARGET_FILE:log_crash_child>")
endif()

# race_sim's full-pipeline replay of a trajectory-pilot race on VQ2 telemetry (IMU only, the ESKF,
# repeated frames): the loop rebuilt from meta.json (the pilot's config as flown, the estimator's)
# decides every logged tick exactly as the race did.
if(RACETICK_BUILD_EXAMPLES)
  set(racetick_replay_run ${RACETICK_TEST_OUTPUT_DIR}/race_sim_replay_trajectory_vq2)
  add_test(NAME "log/race_sim --replay of a trajectory race on VQ2 telemetry is exact"
    COMMAND sh -c "$<TARGET_FILE:race_sim> --track split_s --controller trajectory --telemetry vq2 --seed 1 --out ${racetick_replay_run} --quiet >/dev/null && $<TARGET_FILE:race_sim> --replay ${racetick_replay_run}")
  set_tests_properties("log/race_sim --replay of a trajectory race on VQ2 telemetry is exact"
    PROPERTIES PASS_REGULAR_EXPRESSION "replayed [0-9]+ ticks: 0 commands differ \\(tolerance 1e-09\\), max \\|diff\\| 0, 0 state mismatches"
    LABELS log TIMEOUT 300)
endif()
