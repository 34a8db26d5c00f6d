cmake_minimum_required(VERSION 3.21)  # PROJECT_IS_TOP_LEVEL
project(racetick
  VERSION 0.1.0
  DESCRIPTION "Header-only C++20 race-loop components for autonomous drone racing"
  LANGUAGES CXX)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

option(RACETICK_BUILD_TESTS "Build racetick's tests" ${PROJECT_IS_TOP_LEVEL})
option(RACETICK_BUILD_EXAMPLES "Build racetick's examples" ${PROJECT_IS_TOP_LEVEL})
option(RACETICK_BUILD_BENCHMARKS "Build racetick's benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(RACETICK_WARNINGS_AS_ERRORS "-Werror on racetick's own tests, examples and benchmarks" ON)
# The build is what the test suite costs: a multi-file test area, tool or benchmark compiles as one
# translation unit (they share the heavy pipeline headers). OFF to see a compile error in its own file.
option(RACETICK_UNITY_BUILD "Compile each multi-file test area, tool and benchmark as one translation unit" ON)
option(RACETICK_INSTALL "Generate racetick's install rules" ${PROJECT_IS_TOP_LEVEL})

# The OpenCV modules the library's policies use; forwarded to consumers by racetickConfig.cmake.
set(RACETICK_OPENCV_COMPONENTS core imgproc calib3d imgcodecs dnn videoio)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS ${RACETICK_OPENCV_COMPONENTS})
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Threads REQUIRED)

# The library: INTERFACE only, no warning flags (those are for racetick's own targets, never for
# consumers).
add_library(racetick INTERFACE)
add_library(racetick::racetick ALIAS racetick)
target_compile_features(racetick INTERFACE cxx_std_20)
target_include_directories(racetick INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
foreach(component IN LISTS RACETICK_OPENCV_COMPONENTS)
  target_link_libraries(racetick INTERFACE opencv_${component})
endforeach()
target_link_libraries(racetick INTERFACE Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads)

# Shipped data (tracks, weights, example configs) lives in data/.
set(RACETICK_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/data")

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(RacetickTargets)

if(RACETICK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RACETICK_BUILD_EXAMPLES)
  add_subdirectory(examples)
  add_subdirectory(tools)
endif()
if(RACETICK_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
# Fuzz targets (fuzz/): with the tests they are short ctest runs; scripts/fuzz.sh builds them for libFuzzer.
option(RACETICK_BUILD_FUZZERS "Build racetick's fuzz targets" ${RACETICK_BUILD_TESTS})
if(RACETICK_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

if(RACETICK_INSTALL)
  install(TARGETS racetick EXPORT racetickTargets)
  install(DIRECTORY include/racetick DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/racetick OPTIONAL)
  set(RACETICK_CMAKE_DIR ${CMAKE_INSTALL_DATADIR}/cmake/racetick)
  install(EXPORT racetickTargets NAMESPACE racetick:: DESTINATION ${RACETICK_CMAKE_DIR})
  configure_package_config_file(cmake/racetickConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/racetickConfig.cmake
    INSTALL_DESTINATION ${RACETICK_CMAKE_DIR})
  # Header-only: the version file must not reject a consumer built for another architecture.
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/racetickConfigVersion.cmake
    COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
  install(FILES
    ${CMAKE_CURRENT_BINARY_DIR}/racetickConfig.cmake
    ${CMAKE_CURRENT_BINARY_DIR}/racetickConfigVersion.cmake
    DESTINATION ${RACETICK_CMAKE_DIR})
endif()
