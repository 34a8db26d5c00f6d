# One executable per benchmarks/bench_*.cpp; bench_race_tick is built from race_tick/ (the per-stage
# budget suite and the side-by-side alternatives). support/ holds what they share (options, machine
# info, percentiles, CPU pinning and SCHED_FIFO).
function(racetick_add_benchmark target)
  racetick_add_executable(${target} ${ARGN})
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
endfunction()

file(GLOB benchmark_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(source IN LISTS benchmark_sources)
  get_filename_component(name ${source} NAME_WE)
  racetick_add_benchmark(${name} ${source})
endforeach()
racetick_add_benchmark(bench_race_tick
  race_tick/main.cpp race_tick/scene.cpp race_tick/budget_suite.cpp race_tick/alternatives.cpp)
