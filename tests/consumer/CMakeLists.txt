# A tiny project built against an installed copterhealth (tests/consumer/run.cmake drives it):
# find_package(copterhealth) and link copterhealth::copterhealth, nothing else.
cmake_minimum_required(VERSION 3.20)
project(copterhealth_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(copterhealth 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE copterhealth::copterhealth)
file(WRITE ${CMAKE_BINARY_DIR}/cli.txt "${COPTERHEALTH_EXECUTABLE}")
