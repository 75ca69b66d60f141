# Installs the library into a scratch prefix, then configures, builds and runs a consumer
# project that only knows find_package(isoparam).
#   BUILD_DIR: a configured build of the library to install, or empty: configure and build
#     a library-only tree of PROJECT_DIR in LIB_DIR with BUILD_SHARED_LIBS=SHARED (compiler,
#     launcher and warning flags as the calling build; LIB_DIR is a sibling of the calling
#     build tree, so that a compiler cache sees the same relative paths and hits), with
#     ISOPARAM_BUILD_VIZ=VIZ.
#   VIZ: whether the installed library has the pictures. Without them the package must not
#     name Cairo nor install the picture headers, and the consumer says it has none; with
#     them the consumer draws a picture (a static consumer then links Cairo through the
#     package).
file(REMOVE_RECURSE ${WORK_DIR})
function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(rc)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()
if(NOT BUILD_DIR)
  set(BUILD_DIR ${LIB_DIR})
  run("library configure" ${CMAKE_COMMAND} -S ${PROJECT_DIR} -B ${BUILD_DIR} -G ${GENERATOR}
    -DCMAKE_BUILD_TYPE=Release -DBUILD_SHARED_LIBS=${SHARED}
    -DCMAKE_CXX_COMPILER=${CXX_COMPILER} -DCMAKE_CXX_COMPILER_LAUNCHER=${CXX_LAUNCHER}
    -DISOPARAM_WERROR=${WERROR} -DISOPARAM_BUILD_TESTS=OFF -DISOPARAM_BUILD_BENCH=OFF
    -DISOPARAM_BUILD_TOOLS=OFF -DISOPARAM_BUILD_PYTHON=OFF -DISOPARAM_BUILD_VIZ=${VIZ})
  run("library build" ${CMAKE_COMMAND} --build ${BUILD_DIR} --target isoparam --parallel 2)
endif()
run("install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/prefix)
# What the package links: the exported targets (the config looks for Cairo only when its
# isoparam_WITH_VIZ is on).
file(GLOB _targets ${WORK_DIR}/prefix/lib*/cmake/isoparam/isoparamTargets*.cmake)
set(_named_cairo "")
foreach(_f ${_targets})
  file(READ ${_f} _text)
  if(_text MATCHES "CAIRO")
    list(APPEND _named_cairo ${_f})
  endif()
endforeach()
file(GLOB _config ${WORK_DIR}/prefix/lib*/cmake/isoparam/isoparamConfig.cmake)
file(STRINGS ${_config} _with_viz REGEX "^set\\(isoparam_WITH_VIZ ")
set(_inc ${WORK_DIR}/prefix/include/isoparam)
if(VIZ)
  if(NOT EXISTS ${_inc}/render.hpp OR NOT EXISTS ${_inc}/pictures.hpp)
    message(FATAL_ERROR "the pictures were built but their headers are not installed in ${_inc}")
  endif()
else()
  if(EXISTS ${_inc}/render.hpp OR EXISTS ${_inc}/pictures.hpp)
    message(FATAL_ERROR "built without pictures, yet ${_inc} has their headers")
  endif()
  if(_named_cairo)
    message(FATAL_ERROR "built without pictures, yet the package links Cairo: ${_named_cairo}")
  endif()
  if(NOT _with_viz STREQUAL "set(isoparam_WITH_VIZ OFF)")
    message(FATAL_ERROR "built without pictures, yet ${_config} says '${_with_viz}'")
  endif()
endif()
run("consumer configure" ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK_DIR}/build
  -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DCMAKE_BUILD_TYPE=Release
  -DCMAKE_CXX_COMPILER=${CXX_COMPILER})
run("consumer build" ${CMAKE_COMMAND} --build ${WORK_DIR}/build)
file(GLOB _libs ${WORK_DIR}/prefix/lib*/libisoparam*)
message(STATUS "installed: ${_libs}")
run("consumer run" ${WORK_DIR}/build/consumer ${WORK_DIR}/files)
message(STATUS "${run_output}")
if(VIZ)
  set(_expect "consumer: drew")
else()
  set(_expect "consumer: no pictures in this package")
endif()
string(FIND "${run_output}" "${_expect}" _at)
if(_at LESS 0)
  message(FATAL_ERROR "the consumer did not say '${_expect}' (VIZ=${VIZ})")
endif()
