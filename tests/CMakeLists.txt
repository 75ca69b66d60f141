find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

# Tests and benchmarks find the real volumes here; they skip with a message if absent.
set(ISOPARAM_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Folder of the real test volumes")

add_library(isoparam_testing INTERFACE)
target_include_directories(isoparam_testing INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(isoparam_testing INTERFACE
  ISOPARAM_SHARED_DATA="${ISOPARAM_SHARED_DATA}"
  ISOPARAM_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)

# CGAL (header-only, libcgal-dev) gives marching cubes' exact self-intersection test; without
# it that test is not built.
find_package(CGAL CONFIG QUIET)
if(NOT CGAL_FOUND)
  message(STATUS "CGAL not found: tests/mc/self_intersection_test.cpp is not built")
endif()

# tests/<stage>/*_test.cpp -> one executable per stage, each test discovered by ctest.
file(GLOB _stages LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(_dir ${_stages})
  get_filename_component(_stage ${_dir} NAME)
  if(IS_DIRECTORY ${_dir} AND NOT _stage STREQUAL "distributed")  # run under mpiexec: below
    file(GLOB _srcs CONFIGURE_DEPENDS ${_dir}/*_test.cpp)
    if(_stage STREQUAL "viz" AND NOT ISOPARAM_BUILD_VIZ)
      set(_srcs)  # no pictures built: their tests neither (the CLI's say it refuses them)
    endif()
    if(NOT CGAL_FOUND)
      list(FILTER _srcs EXCLUDE REGEX "/mc/self_intersection_test\\.cpp$")
    endif()
    if(_srcs)
      set(_exe ${_stage}_tests)
      # thread_cap.cpp: ISOPARAM_TEST_MAX_THREADS caps TBB (the ThreadSanitizer job)
      add_executable(${_exe} ${_srcs} ${CMAKE_CURRENT_SOURCE_DIR}/thread_cap.cpp)
      target_link_libraries(${_exe} PRIVATE isoparam::isoparam isoparam_testing
        GTest::gtest GTest::gtest_main GTest::gmock isoparam_warnings
        Eigen3::Eigen OpenVDB::openvdb nlohmann_json::nlohmann_json TBB::tbb)
      target_include_directories(${_exe} PRIVATE ${PROJECT_SOURCE_DIR}/lib)
      if(_stage STREQUAL "cli")
        target_link_libraries(${_exe} PRIVATE PNG::PNG)  # the pictures' pixels are checked
      endif()
      if(_stage STREQUAL "viz")  # the picture tests draw through the stage's Cairo canvas
        target_link_libraries(${_exe} PRIVATE PkgConfig::CAIRO)
      endif()
      if(_stage STREQUAL "mc" AND CGAL_FOUND)
        target_link_libraries(${_exe} PRIVATE CGAL::CGAL)
      endif()
      gtest_discover_tests(${_exe} TEST_PREFIX "${_stage}." DISCOVERY_TIMEOUT 60
        PROPERTIES ENVIRONMENT "ISOPARAM_BIN_DIR=${PROJECT_BINARY_DIR}")
    endif()
  endif()
endforeach()

# The distributed stage's tests, under mpiexec with 1 to 4 ranks (only with ISOPARAM_MPI).
if(ISOPARAM_MPI)
  add_subdirectory(distributed)
endif()

# Labels of the discovered tests by name (realdata, rss: see labels.cmake), read by ctest
# after the lists above.
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_SOURCE_DIR}/labels.cmake)

# The installed package works for a consumer, static and shared: install to a prefix, build
# tests/install/consumer against it and run it. The kind this build makes is installed from
# it; the other is built as a library-only tree by the test itself, with the pictures
# (ISOPARAM_BUILD_VIZ) the other way round, so that every run checks both settings: the
# library builds without them, and the package then needs no Cairo and installs no
# picture headers.
foreach(_kind static shared)
  set(_shared OFF)
  if(_kind STREQUAL "shared")
    set(_shared ON)
  endif()
  if((_shared AND BUILD_SHARED_LIBS) OR (NOT _shared AND NOT BUILD_SHARED_LIBS))
    set(_build_dir ${PROJECT_BINARY_DIR})
    set(_viz ${ISOPARAM_BUILD_VIZ})
  else()
    set(_build_dir "")
    if(ISOPARAM_BUILD_VIZ)
      set(_viz OFF)
    else()
      set(_viz ON)
    endif()
  endif()
  add_test(NAME install.find_package_${_kind}
    COMMAND ${CMAKE_COMMAND}
      -DBUILD_DIR=${_build_dir} -DSHARED=${_shared} -DVIZ=${_viz} -DPROJECT_DIR=${PROJECT_SOURCE_DIR}
      -DLIB_DIR=${PROJECT_BINARY_DIR}-${_kind}-install-check
      -DGENERATOR=${CMAKE_GENERATOR} -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
      -DCXX_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER} -DWERROR=${ISOPARAM_WERROR}
      -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/install/consumer
      -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_${_kind}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/install/check_install.cmake)
  set_tests_properties(install.find_package_${_kind} PROPERTIES TIMEOUT 1500 LABELS install)
endforeach()
add_subdirectory(fuzz)

# The example server (tools/server_example) against the installed package: jobs cancelled,
# refused, failed and done, the good outputs equal to the CLI's.
if(ISOPARAM_BUILD_TOOLS)
  add_test(NAME server.example
    COMMAND ${CMAKE_COMMAND}
      -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSERVER_DIR=${PROJECT_SOURCE_DIR}/tools/server_example
      -DCXX_COMPILER=${CMAKE_CXX_COMPILER} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/server_example
      -P ${CMAKE_CURRENT_SOURCE_DIR}/server/check_server.cmake)
  set_tests_properties(server.example PROPERTIES TIMEOUT 900 LABELS install)
endif()
