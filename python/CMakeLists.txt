# The Python module `isoparam` (pybind11): a package folder with the extension `_core`, the
# pure-Python part and the type stub, laid out in the build tree as it is installed, so
# PYTHONPATH=<build>/python imports it. Debian's interpreter by default: the PATH's python3
# may be another build without numpy.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the module")
endif()
find_package(Python3 3.8 COMPONENTS Interpreter Development.Module)
if(Python3_FOUND)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(STATUS "isoparam: Python module skipped (needs python3-dev and pybind11-dev; "
                 "ISOPARAM_BUILD_PYTHON=OFF silences this)")
  return()
endif()

set(ISOPARAM_PYTHON_INSTALL_DIR
  "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
  CACHE STRING "Where `cmake --install` puts the isoparam package, relative to the prefix")

set(_pkg ${CMAKE_CURRENT_BINARY_DIR}/isoparam)
file(GLOB ISOPARAM_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# NO_EXTRAS: no LTO (the link would redo the whole library on these 2 cores).
pybind11_add_module(isoparam_python MODULE NO_EXTRAS ${ISOPARAM_PY_SOURCES})
set_target_properties(isoparam_python PROPERTIES OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY ${_pkg})
target_link_libraries(isoparam_python PRIVATE isoparam::isoparam TBB::tbb
  nlohmann_json::nlohmann_json isoparam_warnings)
target_compile_definitions(isoparam_python PRIVATE ISOPARAM_VERSION="${PROJECT_VERSION}")

# The package's Python files, copied beside the extension at build time.
set(ISOPARAM_PY_FILES __init__.py __init__.pyi py.typed)
set(_copied)
foreach(f ${ISOPARAM_PY_FILES})
  add_custom_command(OUTPUT ${_pkg}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/isoparam/${f} ${_pkg}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/isoparam/${f})
  list(APPEND _copied ${_pkg}/${f})
endforeach()
add_custom_target(isoparam_python_files ALL DEPENDS ${_copied})
add_dependencies(isoparam_python isoparam_python_files)

install(TARGETS isoparam_python LIBRARY DESTINATION ${ISOPARAM_PYTHON_INSTALL_DIR}/isoparam
  COMPONENT python)
foreach(f ${ISOPARAM_PY_FILES})
  install(FILES isoparam/${f} DESTINATION ${ISOPARAM_PYTHON_INSTALL_DIR}/isoparam COMPONENT python)
endforeach()

if(ISOPARAM_BUILD_TESTS AND TARGET isoparam_cli)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy, pytest"
    RESULT_VARIABLE _have_pytest OUTPUT_QUIET ERROR_QUIET)
  if(NOT _have_pytest EQUAL 0)
    message(STATUS "isoparam: Python tests skipped (${Python3_EXECUTABLE} lacks numpy or pytest: "
                   "python3-numpy, python3-pytest)")
    return()
  endif()
  # One ctest test per test file (they run in parallel under ctest -j).
  file(GLOB _py_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.py)
  foreach(t ${_py_tests})
    get_filename_component(_name ${t} NAME_WE)
    string(REGEX REPLACE "^test_" "" _name ${_name})
    add_test(NAME python.${_name}
      COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${t})
    set_tests_properties(python.${_name} PROPERTIES TIMEOUT 600 ENVIRONMENT
      "PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};ISOPARAM_CLI=$<TARGET_FILE:isoparam_cli>;ISOPARAM_SHARED_DATA=${ISOPARAM_SHARED_DATA};ISOPARAM_TEST_TMP=${CMAKE_CURRENT_BINARY_DIR}/tmp;ISOPARAM_BUILD_DIR=${PROJECT_BINARY_DIR};ISOPARAM_PYTHON_INSTALL_DIR=${ISOPARAM_PYTHON_INSTALL_DIR}")
  endforeach()
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)
endif()
