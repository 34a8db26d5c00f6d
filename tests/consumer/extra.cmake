# Consumer projects: one builds against the *installed* package (find_package CONFIG), one pulls
# racetick in with add_subdirectory. Both configure, build and run a tiny host program.
set(consumer_work ${CMAKE_CURRENT_BINARY_DIR}/consumer)
add_test(NAME consumer/install
  COMMAND ${CMAKE_COMMAND} --install ${PROJECT_BINARY_DIR} --prefix ${consumer_work}/prefix)
set_tests_properties(consumer/install PROPERTIES FIXTURES_SETUP racetick_installed LABELS consumer)

foreach(kind find_package add_subdirectory)
  add_test(NAME consumer/${kind}
    COMMAND ${CMAKE_COMMAND}
      -DKIND=${kind}
      -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer/${kind}
      -DBINARY=${consumer_work}/${kind}
      -DPREFIX=${consumer_work}/prefix
      -DRACETICK_SOURCE_DIR=${PROJECT_SOURCE_DIR}
      -DGENERATOR=${CMAKE_GENERATOR}
      -DCXX=${CMAKE_CXX_COMPILER}
      -P ${PROJECT_SOURCE_DIR}/cmake/run_consumer.cmake)
  set_tests_properties(consumer/${kind} PROPERTIES LABELS consumer TIMEOUT 600)
endforeach()
set_tests_properties(consumer/find_package PROPERTIES FIXTURES_REQUIRED racetick_installed)
