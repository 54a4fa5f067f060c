# The Python package `ptsim` (engine/python/ptsim/): pure-Python readers of run and sweep files
# (readers.py: h5py, numpy, pandas only) and the extension module ptsim._core (module.cpp,
# pybind11 from Debian's pybind11-dev) with design, run and sweep.
#
# Build tree: ${PROJECT_BINARY_DIR}/python/ptsim/ holds the package (the .py files copied at every
# build and _core*.so), so that
#     PYTHONPATH=build/python /usr/bin/python3 -c "import ptsim"
# works. `cmake --install` puts the package in PTSIM_PYTHON_INSTALL_DIR (default: the
# interpreter's site-packages directory under the install prefix: on Debian
# lib/python3.11/dist-packages, which /usr/bin/python3 searches for the default prefix /usr/local).
option(PTSIM_BUILD_PYTHON "Build the Python module ptsim (pybind11-dev, python3-dev)" ON)
if(NOT PTSIM_BUILD_PYTHON)
  return()
endif()

# The system interpreter (Debian's numpy, h5py, pandas), not the first python3 on PATH.
set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the ptsim module")
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 CONFIG REQUIRED)

set(PTSIM_PYTHON_PACKAGE_DIR ${PROJECT_BINARY_DIR}/python/ptsim)
pybind11_add_module(ptsim_python_core NO_EXTRAS module.cpp)  # NO_EXTRAS: no LTO (faster builds)
target_link_libraries(ptsim_python_core PRIVATE ptsim_cli_commands ptsim_sweep ptsim_hdf5
                      ptsim_scenario ptsim_simulation ptsim_io)
ptsim_warnings(ptsim_python_core)
set_target_properties(ptsim_python_core PROPERTIES OUTPUT_NAME _core
                      LIBRARY_OUTPUT_DIRECTORY ${PTSIM_PYTHON_PACKAGE_DIR})

# The pure-Python files of the package, copied beside the extension.
set(PTSIM_PYTHON_SOURCES __init__.py readers.py export.py)
set(copied)
foreach(f ${PTSIM_PYTHON_SOURCES})
  add_custom_command(OUTPUT ${PTSIM_PYTHON_PACKAGE_DIR}/${f}
                     COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/ptsim/${f}
                             ${PTSIM_PYTHON_PACKAGE_DIR}/${f}
                     DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ptsim/${f})
  list(APPEND copied ${PTSIM_PYTHON_PACKAGE_DIR}/${f})
endforeach()
add_custom_target(ptsim_python_package ALL DEPENDS ${copied})
add_dependencies(ptsim_python_core ptsim_python_package)

if(NOT DEFINED PTSIM_PYTHON_INSTALL_DIR)
  # Relative to the install prefix (so that `cmake --install build --prefix P` relocates it).
  execute_process(
    COMMAND ${Python3_EXECUTABLE} -c
            "import sysconfig; p = sysconfig.get_path('platlib', 'posix_prefix', vars={'platbase': '/', 'base': '/'}).lstrip('/'); print(p.replace('site-packages', 'dist-packages') if 'dist-packages' in sysconfig.get_path('platlib') else p)"
    OUTPUT_VARIABLE PTSIM_PYTHON_INSTALL_DIR OUTPUT_STRIP_TRAILING_WHITESPACE)
endif()
set(PTSIM_PYTHON_INSTALL_DIR ${PTSIM_PYTHON_INSTALL_DIR} CACHE PATH
    "Where cmake --install puts the ptsim package (relative: under CMAKE_INSTALL_PREFIX)")
install(TARGETS ptsim_python_core LIBRARY DESTINATION ${PTSIM_PYTHON_INSTALL_DIR}/ptsim)
list(TRANSFORM PTSIM_PYTHON_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/ptsim/)
install(FILES ${PTSIM_PYTHON_SOURCES} DESTINATION ${PTSIM_PYTHON_INSTALL_DIR}/ptsim)
