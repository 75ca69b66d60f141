# Installs the library into a scratch prefix, then configures, builds and runs a consumer
# project that only knows find_package(isoparam).
#   BUILD_DIR: a configured build of the library to install, or empty: configure and build
#     a library-only tree of PROJECT_DIR in LIB_DIR with BUILD_SHARED_LIBS=SHARED (compiler,
#     launcher and warning flags as the calling build; LIB_DIR is a sibling of the calling
#     build tree, so that a compiler cache sees the same relative paths and hits).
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
    -DISOPARAM_BUILD_TOOLS=OFF -DISOPARAM_BUILD_PYTHON=OFF)
  run("library build" ${CMAKE_COMMAND} --build ${BUILD_DIR} --target isoparam --parallel 2)
endif()
run("install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/prefix)
run("consumer configure" ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK_DIR}/build
  -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DCMAKE_BUILD_TYPE=Release
  -DCMAKE_CXX_COMPILER=${CXX_COMPILER})
run("consumer build" ${CMAKE_COMMAND} --build ${WORK_DIR}/build)
file(GLOB _libs ${WORK_DIR}/prefix/lib*/libisoparam*)
message(STATUS "installed: ${_libs}")
run("consumer run" ${WORK_DIR}/build/consumer ${WORK_DIR}/files)
message(STATUS "${run_output}")
