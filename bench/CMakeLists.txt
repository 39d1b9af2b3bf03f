find_package(benchmark REQUIRED)
file(GLOB COPTERHEALTH_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
add_executable(copterhealth_bench ${COPTERHEALTH_BENCH_SOURCES})
target_link_libraries(copterhealth_bench PRIVATE copterhealth benchmark::benchmark benchmark::benchmark_main)

# Instruction counts of the 4-mode cycle (bench/instruction-count.sh, docs/performance.md).
add_executable(copterhealth_cycle_count cycle_count.cpp)
target_link_libraries(copterhealth_cycle_count PRIVATE copterhealth)
