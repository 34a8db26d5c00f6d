# Compile-fail checks: each file must compile as written (control) and must fail to compile with
# -DRACETICK_COMPILE_FAIL, with the compiler output matching the file's `// expect:` regex.
# They run the compiler directly (syntax only), so they are parallel-safe and need no build step.
get_target_property(racetick_eigen_includes Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
file(GLOB compile_fail_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/concepts/compile_fail/*.cpp)
foreach(source IN LISTS compile_fail_sources)
  get_filename_component(name ${source} NAME_WE)
  add_test(NAME concepts/compile_fail/${name}
    COMMAND ${CMAKE_COMMAND}
      -DCOMPILER=${CMAKE_CXX_COMPILER}
      -DSOURCE=${source}
      "-DINCLUDES=${PROJECT_SOURCE_DIR}/include\;${CMAKE_CURRENT_SOURCE_DIR}/concepts/compile_fail"
      "-DSYSTEM_INCLUDES=${racetick_eigen_includes}"
      -P ${PROJECT_SOURCE_DIR}/cmake/expect_compile_failure.cmake)
  set_tests_properties(concepts/compile_fail/${name} PROPERTIES LABELS concepts)
endforeach()
