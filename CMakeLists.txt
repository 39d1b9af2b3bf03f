cmake_minimum_required(VERSION 3.20)
project(copterhealth VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(COPTERHEALTH_BUILD_TESTS "Build the unit tests" ON)
option(COPTERHEALTH_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(COPTERHEALTH_BUILD_PYTHON "Build the Python module when pybind11 and Python 3 are found" ON)
option(COPTERHEALTH_WITH_MPI "campaign spreads its flights over MPI ranks (OpenMPI, Debian libopenmpi-dev)" OFF)
option(COPTERHEALTH_NATIVE "Optimise for this machine's CPU (-march=native): not portable, off by default" OFF)
if(COPTERHEALTH_NATIVE)
  # -march=native itself is a PUBLIC option of the library (below): every target links it.
  # GCC 12's AVX and AVX-512 intrinsics initialise their "don't care" operands with themselves
  # (__m256d __Y = __Y), which -Wall, once they are inlined, reports some 2 400 times in this
  # build (GCC bug 105593, fixed in GCC 13). The portable build, which CI compiles, keeps
  # these warnings.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    add_compile_options(-Wno-uninitialized -Wno-maybe-uninitialized)
  endif()
endif()
option(COPTERHEALTH_BUILD_FUZZERS "Build the libFuzzer targets of tests/fuzz (clang only; scripts/fuzz.sh)" OFF)
if(COPTERHEALTH_BUILD_FUZZERS AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "COPTERHEALTH_BUILD_FUZZERS needs clang (libFuzzer), e.g. -DCMAKE_CXX_COMPILER=clang++-14")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Boost 1.74 REQUIRED)  # header-only: Boost.Math for confidence intervals
find_package(Threads REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # SHA-256 of the field test bench's labels

# Built-in scenarios live as YAML files in scenarios/ and are embedded in the library.
include(cmake/EmbedScenarios.cmake)
embed_scenarios(${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_scenarios.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/paper.yaml
  ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/marginal.yaml
  ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/ramp.yaml)

# One library target: every translation unit under src/ (layers mirror include/copterhealth/).
file(GLOB_RECURSE COPTERHEALTH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(copterhealth ${COPTERHEALTH_SOURCES}
  ${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_scenarios.cpp)
add_library(copterhealth::copterhealth ALIAS copterhealth)
target_include_directories(copterhealth PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(copterhealth PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE yaml-cpp Boost::headers OpenSSL::Crypto)
target_compile_options(copterhealth PRIVATE -Wall -Wextra -Wpedantic)
if(COPTERHEALTH_NATIVE)
  # PUBLIC: the library, every target of this build and code built against the installed
  # package must see the same instruction set. Eigen aligns its fixed-size types to the widest
  # vector it may use (64 bytes with AVX-512, 16 with SSE2), so a consumer built without
  # -march=native would disagree with the library on their layout.
  target_compile_options(copterhealth PUBLIC -march=native)
endif()
set_target_properties(copterhealth PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The command-line tool: parses, wires, prints; no math here.
file(GLOB COPTERHEALTH_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/copterhealth/*.cpp)
add_executable(copterhealth_cli ${COPTERHEALTH_APP_SOURCES})
set_target_properties(copterhealth_cli PROPERTIES OUTPUT_NAME copterhealth)
target_link_libraries(copterhealth_cli PRIVATE copterhealth CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(copterhealth_cli PRIVATE -Wall -Wextra -Wpedantic)
target_compile_definitions(copterhealth_cli PRIVATE
  COPTERHEALTH_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}" COPTERHEALTH_VERSION="${PROJECT_VERSION}")
if(COPTERHEALTH_WITH_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  target_link_libraries(copterhealth_cli PRIVATE MPI::MPI_CXX)
  target_compile_definitions(copterhealth_cli PRIVATE COPTERHEALTH_WITH_MPI=1)
endif()

# Installation: headers, the library with an exported copterhealth::copterhealth target and
# copterhealthConfig.cmake (find_package(copterhealth)), the CLI and the report script it runs.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set(COPTERHEALTH_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/copterhealth)
install(TARGETS copterhealth EXPORT copterhealthTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS copterhealth_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/copterhealth DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES python/report/make_report.py python/report/log_report.py python/report/campaign_table.py
  DESTINATION ${CMAKE_INSTALL_DATADIR}/copterhealth)
install(EXPORT copterhealthTargets NAMESPACE copterhealth:: DESTINATION ${COPTERHEALTH_CMAKE_DIR})
configure_package_config_file(cmake/copterhealthConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/copterhealthConfig.cmake
  INSTALL_DESTINATION ${COPTERHEALTH_CMAKE_DIR}
  PATH_VARS CMAKE_INSTALL_BINDIR)
# 0.x: a minor version may change the interface.
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/copterhealthConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/copterhealthConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/copterhealthConfigVersion.cmake DESTINATION ${COPTERHEALTH_CMAKE_DIR})

# The Python module, for the Python that scripts/find-python.sh finds (the one with NumPy that
# the tests use) unless -DPython_EXECUTABLE=... names another.
if(COPTERHEALTH_BUILD_PYTHON)
  if(NOT Python_EXECUTABLE)
    execute_process(COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/find-python.sh
      OUTPUT_VARIABLE found_python OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE found_python_rc)
    if(found_python_rc EQUAL 0)
      execute_process(COMMAND ${found_python} -c "import sys; print(sys.executable)"
        OUTPUT_VARIABLE found_python OUTPUT_STRIP_TRAILING_WHITESPACE)
      set(Python_EXECUTABLE ${found_python} CACHE FILEPATH "Python for the module and the tests")
    endif()
  endif()
  find_package(Python 3 COMPONENTS Interpreter Development.Module)
  if(Python_FOUND)
    find_package(pybind11 2.6 CONFIG)
  endif()
  if(Python_FOUND AND pybind11_FOUND)
    message(STATUS "copterhealth: Python module for ${Python_EXECUTABLE} (pybind11 ${pybind11_VERSION})")
    add_subdirectory(python/bindings)
  else()
    message(STATUS "copterhealth: Python module not built (needs python3-dev and pybind11-dev)")
  endif()
endif()

if(COPTERHEALTH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(COPTERHEALTH_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(COPTERHEALTH_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
