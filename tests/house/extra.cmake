# The house rules of include/racetick/ (cmake/check_house_rules.cmake): includes go down the layers of
# docs/architecture.md, no POSIX header in a public header, no header over 500 lines, pi from <numbers>.
add_test(NAME house/include_rules
  COMMAND ${CMAKE_COMMAND} -DRACETICK_INCLUDE_DIR=${PROJECT_SOURCE_DIR}/include
          -P ${PROJECT_SOURCE_DIR}/cmake/check_house_rules.cmake)
set_tests_properties(house/include_rules PROPERTIES LABELS house)
