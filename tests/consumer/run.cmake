# The consumer test: install the build to a fresh prefix, configure and build tests/consumer
# against it with find_package(copterhealth), run it and the installed CLI.
#   cmake -DBUILD_DIR=<build> -DSOURCE_DIR=<tests/consumer> -DWORK_DIR=<scratch>
#         [-DCXX_COMPILER=<c++>] [-DCXX_FLAGS=<flags>] [-DPYTHON=<python3> -DPYTHON_DIR=<dir>] -P run.cmake
# With PYTHON (a build with the Python module), the module must be installed in
# <prefix>/<PYTHON_DIR> and import from there.
cmake_minimum_required(VERSION 3.20)
file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix}
  OUTPUT_QUIET COMMAND_ERROR_IS_FATAL ANY)
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK_DIR}/build -DCMAKE_BUILD_TYPE=Release
  -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
  -DCMAKE_CXX_COMPILER=${CXX_COMPILER} "-DCMAKE_CXX_FLAGS=${CXX_FLAGS}"
  OUTPUT_QUIET COMMAND_ERROR_IS_FATAL ANY)
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK_DIR}/build COMMAND_ERROR_IS_FATAL ANY)
execute_process(COMMAND ${WORK_DIR}/build/consumer COMMAND_ERROR_IS_FATAL ANY)
# The CLI the package names must be the installed one, and run.
file(READ ${WORK_DIR}/build/cli.txt cli)
if(NOT cli STREQUAL "${prefix}/bin/copterhealth")
  message(FATAL_ERROR "COPTERHEALTH_EXECUTABLE is '${cli}', expected '${prefix}/bin/copterhealth'")
endif()
execute_process(COMMAND ${cli} scenario list OUTPUT_VARIABLE scenarios COMMAND_ERROR_IS_FATAL ANY)
if(NOT scenarios MATCHES "paper")
  message(FATAL_ERROR "installed CLI: 'scenario list' printed '${scenarios}'")
endif()
foreach(file include/copterhealth/io/ulog.hpp share/copterhealth/make_report.py share/copterhealth/log_report.py)
  if(NOT EXISTS ${prefix}/${file})
    message(FATAL_ERROR "not installed: ${file}")
  endif()
endforeach()
file(GLOB_RECURSE version_file ${prefix}/*/copterhealthConfigVersion.cmake)
if(NOT version_file)
  message(FATAL_ERROR "not installed: copterhealthConfigVersion.cmake")
endif()
if(PYTHON)
  execute_process(COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${prefix}/${PYTHON_DIR} PYTHONNOUSERSITE=1
    ${PYTHON} -c "import copterhealth; print(copterhealth.__file__)"
    OUTPUT_VARIABLE module OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
  if(NOT module MATCHES "^${prefix}/${PYTHON_DIR}/copterhealth")
    message(FATAL_ERROR "the Python module imports from '${module}', not from ${prefix}/${PYTHON_DIR}")
  endif()
endif()
message(STATUS "consumer project built and run against ${prefix}")
