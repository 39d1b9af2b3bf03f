# The Python module `copterhealth` (docs/python.md), built into <build>/python so that
# PYTHONPATH=<build>/python imports it from the build tree.
pybind11_add_module(copterhealth_python NO_EXTRAS module.cpp)
set_target_properties(copterhealth_python PROPERTIES
  OUTPUT_NAME copterhealth
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_link_libraries(copterhealth_python PRIVATE copterhealth nlohmann_json::nlohmann_json)
target_compile_options(copterhealth_python PRIVATE -Wall -Wextra)
target_compile_definitions(copterhealth_python PRIVATE COPTERHEALTH_VERSION="${PROJECT_VERSION}")

# `cmake --install` puts the module in that Python's site-packages directory relative to the
# install prefix: for Debian's python3 and the default prefix /usr/local that is
# lib/python3.X/dist-packages, where it finds the module without PYTHONPATH; for a Python of its
# own prefix (a venv, pyenv) lib/python3.X/site-packages. COPTERHEALTH_PYTHON_INSTALL_DIR
# (relative to the prefix) chooses another.
execute_process(COMMAND ${Python_EXECUTABLE} -c [=[
import os, site, sys
for base in ("/usr/local", sys.prefix):
    for directory in site.getsitepackages():
        if directory.startswith(base.rstrip("/") + "/"):
            print(os.path.relpath(directory, base))
            sys.exit(0)
print("lib/python%d.%d/site-packages" % sys.version_info[:2])
]=] OUTPUT_VARIABLE python_install_dir OUTPUT_STRIP_TRAILING_WHITESPACE)
set(COPTERHEALTH_PYTHON_INSTALL_DIR ${python_install_dir} CACHE STRING
  "Where cmake --install puts the Python module, relative to the install prefix")
install(TARGETS copterhealth_python LIBRARY DESTINATION ${COPTERHEALTH_PYTHON_INSTALL_DIR} OPTIONAL)
