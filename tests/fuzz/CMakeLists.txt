# libFuzzer targets (docs/robustness.md), built with -DCOPTERHEALTH_BUILD_FUZZERS=ON and clang.
# scripts/fuzz.sh configures build-fuzz with the whole library instrumented
# (-fsanitize=fuzzer-no-link,address,undefined) and runs each target for a bounded time.
set(COPTERHEALTH_FUZZ_TARGETS ulog_fuzz csv_fuzz recorded_flight_fuzz scenario_fuzz model_json_fuzz
  mixture_json_fuzz dataflash_fuzz)
foreach(target IN LISTS COPTERHEALTH_FUZZ_TARGETS)
  add_executable(${target} ${CMAKE_CURRENT_SOURCE_DIR}/${target}.cpp)
  target_link_libraries(${target} PRIVATE copterhealth)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
add_custom_target(copterhealth_fuzzers DEPENDS ${COPTERHEALTH_FUZZ_TARGETS})
