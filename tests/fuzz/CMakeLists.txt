# Fuzz targets, one per file format (the volume readers, and the PLY and OBJ mesh readers
# that `isoparam resample IN` reaches): fuzz_<format>.cpp defines LLVMFuzzerTestOneInput
# (and the seeds and dictionary of its smoke driver).
#
# - With tests on (any compiler): fuzz_<format>_smoke links each target with smoke_main.cpp,
#   a deterministic mutation driver, registered as ctest "fuzz.<format>_smoke".
# - With ISOPARAM_BUILD_FUZZ=ON and clang: fuzz_<format> are real libFuzzer binaries
#   (-fsanitize=fuzzer,address,undefined) over an instrumented copy of the volume readers.
#   Run, e.g.:
#     build/tests/fuzz/fuzz_nrrd_smoke --iterations 0 --write-corpus corpus/nrrd
#     build/tests/fuzz/fuzz_nrrd -max_total_time=60 -rss_limit_mb=2048 corpus/nrrd
set(ISOPARAM_FUZZ_FORMATS nrrd nifti vdb raw ply obj)
# Mutations per smoke run: each run takes about a second on one core (Release), a few
# in Debug.
set(_smoke_iterations_nrrd 20000)
set(_smoke_iterations_nifti 10000)
set(_smoke_iterations_vdb 600)
set(_smoke_iterations_raw 20000)
set(_smoke_iterations_ply 20000)
set(_smoke_iterations_obj 20000)

if(ISOPARAM_BUILD_TESTS)
  foreach(_fmt ${ISOPARAM_FUZZ_FORMATS})
    set(_exe fuzz_${_fmt}_smoke)
    add_executable(${_exe} fuzz_${_fmt}.cpp smoke_main.cpp)
    target_compile_definitions(${_exe} PRIVATE ISOPARAM_FUZZ_FORMAT="${_fmt}")
    target_include_directories(${_exe} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
    target_link_libraries(${_exe} PRIVATE isoparam::isoparam isoparam_nifti OpenVDB::openvdb
                                          TBB::tbb isoparam_warnings)
    add_test(NAME fuzz.${_fmt}_smoke
             COMMAND ${_exe} --iterations ${_smoke_iterations_${_fmt}}
             WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(fuzz.${_fmt}_smoke PROPERTIES TIMEOUT 120 LABELS fuzz)
  endforeach()
  # The NIfTI reader's tests write their inputs with nifticlib.
  if(TARGET volume_tests)
    target_link_libraries(volume_tests PRIVATE isoparam_nifti)
  endif()
endif()

if(ISOPARAM_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(WARNING "ISOPARAM_BUILD_FUZZ needs clang (libFuzzer); "
                    "configure with -DCMAKE_CXX_COMPILER=clang++. Only the smoke drivers are built.")
    return()
  endif()
  set(_fuzz_flags -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer -g)
  # The readers, instrumented for coverage-guided fuzzing (the library target itself is
  # left as configured). Only the volume and mesh stages and the lattice are needed.
  file(GLOB _fuzz_io_sources CONFIGURE_DEPENDS
       ${PROJECT_SOURCE_DIR}/lib/util/*.cpp ${PROJECT_SOURCE_DIR}/lib/volume/*.cpp
       ${PROJECT_SOURCE_DIR}/lib/mesh/*.cpp)
  add_library(isoparam_fuzz_io STATIC ${_fuzz_io_sources})
  target_compile_features(isoparam_fuzz_io PUBLIC cxx_std_20)
  target_include_directories(isoparam_fuzz_io PUBLIC ${PROJECT_SOURCE_DIR}/lib/util/include
                             ${PROJECT_SOURCE_DIR}/lib/volume/include
                             ${PROJECT_SOURCE_DIR}/lib/mesh/include)
  target_compile_options(isoparam_fuzz_io PRIVATE
    -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
  target_link_libraries(isoparam_fuzz_io PUBLIC TBB::tbb ZLIB::ZLIB isoparam_nifti
                                                OpenVDB::openvdb Threads::Threads
                                                nlohmann_json::nlohmann_json
                                         PRIVATE isoparam_warnings)
  foreach(_fmt ${ISOPARAM_FUZZ_FORMATS})
    add_executable(fuzz_${_fmt} fuzz_${_fmt}.cpp)
    target_include_directories(fuzz_${_fmt} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
    target_compile_options(fuzz_${_fmt} PRIVATE ${_fuzz_flags})
    target_link_options(fuzz_${_fmt} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(fuzz_${_fmt} PRIVATE isoparam_fuzz_io isoparam_warnings)
  endforeach()
endif()
