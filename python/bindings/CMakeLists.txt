# The Python module `copterhealth` (docs/python.md), built into <build>/python so that
# PYTHONPATH=<build>/python imports it from the build tree.
pybind11_add_module(copterhealth_python NO_EXTRAS module.cpp)
set_target_properties(copterhealth_python PROPERTIES
  OUTPUT_NAME copterhealth
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_link_libraries(copterhealth_python PRIVATE copterhealth nlohmann_json::nlohmann_json)
target_compile_options(copterhealth_python PRIVATE -Wall -Wextra)
target_compile_definitions(copterhealth_python PRIVATE COPTERHEALTH_VERSION="${PROJECT_VERSION}")
