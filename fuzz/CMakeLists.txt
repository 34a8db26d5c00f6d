# Fuzz targets: fuzz_<target>.cpp, each a standard LLVMFuzzerTestOneInput, with its seed corpus in
# corpus/<target>/ (the shipped files plus every input the fuzzers found a bug with). Two builds:
#  - default (any compiler): each target linked with standalone_driver.cpp, which runs the corpus and
#    a fixed number of seeded mutations; registered in ctest (label fuzz), so the default and the
#    sanitizer passes run them within seconds.
#  - RACETICK_LIBFUZZER=ON (clang 14, scripts/fuzz.sh, build/fuzz): linked with -fsanitize=fuzzer for
#    long coverage-guided runs. Not in CI.
option(RACETICK_LIBFUZZER "Link the fuzz targets with libFuzzer (clang) instead of the standalone driver" OFF)

# target name and its ctest mutation count (the slow ones get fewer).
set(racetick_fuzz_targets
  track_map 5000
  quad_config 5000
  vehicle_preset 5000
  pid_pilot_config 5000
  trajectory_pilot_config 2000
  sim_host_config 5000
  policy_weights 300
  run_log 600
  race_tick 2000)

list(LENGTH racetick_fuzz_targets n)
math(EXPR last "${n} - 1")
foreach(i RANGE 0 ${last} 2)
  math(EXPR j "${i} + 1")
  list(GET racetick_fuzz_targets ${i} name)
  list(GET racetick_fuzz_targets ${j} mutations)
  set(target fuzz_${name})
  if(RACETICK_LIBFUZZER)
    racetick_add_executable(${target} fuzz_${name}.cpp)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  else()
    racetick_add_executable(${target} fuzz_${name}.cpp standalone_driver.cpp)
    if(RACETICK_BUILD_TESTS)
      add_test(NAME fuzz/${name}
        COMMAND ${target} --mutations=${mutations} --seed=1 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
      set_tests_properties(fuzz/${name} PROPERTIES LABELS fuzz WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    endif()
  endif()
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
endforeach()
