cmake_minimum_required(VERSION 3.21)
project(racetick_consumer_add_subdirectory LANGUAGES CXX)
# RACETICK_SOURCE_DIR points at the racetick checkout; as a subproject it builds no tests of its own.
add_subdirectory(${RACETICK_SOURCE_DIR} racetick)
add_executable(consumer ../consumer_main.cpp)
target_link_libraries(consumer PRIVATE racetick::racetick)
# Consumers must not inherit racetick's -Werror.
get_target_property(flags racetick::racetick INTERFACE_COMPILE_OPTIONS)
if(flags MATCHES "Werror")
  message(FATAL_ERROR "racetick leaks -Werror to consumers")
endif()
