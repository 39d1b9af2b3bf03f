find_package(GTest REQUIRED)
# Boost.Math (closed forms, quadrature, high precision) for independent reference values.
find_package(Boost 1.74 REQUIRED)
# One test binary: every *_test.cpp under tests/ (mirroring the layers of include/).
file(GLOB_RECURSE COPTERHEALTH_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
# The fuzz targets' functions (without their libFuzzer entry points) replay the committed corpora
# and crash inputs (tests/io/fuzz_regression_test.cpp).
file(GLOB COPTERHEALTH_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/*_fuzz.cpp)
add_executable(copterhealth_tests ${COPTERHEALTH_TEST_SOURCES} ${COPTERHEALTH_FUZZ_SOURCES})
target_link_libraries(copterhealth_tests PRIVATE copterhealth GTest::gtest GTest::gtest_main
  nlohmann_json::nlohmann_json Boost::headers)
target_include_directories(copterhealth_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(copterhealth_tests PRIVATE -Wall -Wextra)
target_compile_definitions(copterhealth_tests PRIVATE COPTERHEALTH_FUZZ_NO_MAIN
  COPTERHEALTH_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  COPTERHEALTH_CLI="$<TARGET_FILE:copterhealth_cli>")
add_dependencies(copterhealth_tests copterhealth_cli)
include(GoogleTest)
gtest_discover_tests(copterhealth_tests DISCOVERY_TIMEOUT 60)

# The installed package: install to a scratch prefix, build tests/consumer against it.
add_test(NAME InstalledPackage.ConsumerProjectBuildsAndRuns
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
    "-DCXX_FLAGS=${CMAKE_CXX_FLAGS}"  # the same compiler and flags (a sanitizer build's library needs them)
    "-DPYTHON=$<$<TARGET_EXISTS:copterhealth_python>:${Python_EXECUTABLE}>"
    "-DPYTHON_DIR=${COPTERHEALTH_PYTHON_INSTALL_DIR}"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
set_tests_properties(InstalledPackage.ConsumerProjectBuildsAndRuns PROPERTIES TIMEOUT 600)

# The long numerical run (docs/robustness.md, "The 10^6-step run"): its own executable with the CTest
# label "long"; `ctest -LE long` leaves it out (scripts/sanitize.sh does).
add_executable(copterhealth_long_tests ${CMAKE_CURRENT_SOURCE_DIR}/long/long_run.cpp)
target_link_libraries(copterhealth_long_tests PRIVATE copterhealth GTest::gtest GTest::gtest_main)
target_include_directories(copterhealth_long_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(copterhealth_long_tests PRIVATE -Wall -Wextra)
gtest_discover_tests(copterhealth_long_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS long TIMEOUT 3000)
