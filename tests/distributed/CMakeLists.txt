# One program with every distributed test (its own main: MPI_Init, gtest on every rank,
# only rank 0 prints), run under mpiexec with R = 1, 2, 3 and 4 ranks, oversubscribed (this
# machine has fewer cores). Open MPI refuses root without the two ALLOW variables and, in
# containers, needs the shared-memory transport without its single-copy mechanism.
file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(FILTER _srcs EXCLUDE REGEX "mpirun_signal_test\\.cpp$")  # its own program, below
add_executable(distributed_tests ${_srcs} ${CMAKE_CURRENT_SOURCE_DIR}/mpi_main.cpp)
target_link_libraries(distributed_tests PRIVATE isoparam::isoparam isoparam_testing
  GTest::gtest GTest::gmock isoparam_warnings MPI::MPI_CXX nlohmann_json::nlohmann_json TBB::tbb)
target_include_directories(distributed_tests PRIVATE ${PROJECT_SOURCE_DIR}/lib)
set(_mpi_env
  "OMPI_ALLOW_RUN_AS_ROOT=1" "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1"
  "OMPI_MCA_btl_vader_single_copy_mechanism=none" "OMPI_MCA_rmaps_base_oversubscribe=1"
  "ISOPARAM_BIN_DIR=${PROJECT_BINARY_DIR}")
foreach(_r 1 2 3 4)
  add_test(NAME distributed.ranks_${_r}
    COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${_r} ${MPIEXEC_PREFLAGS}
            $<TARGET_FILE:distributed_tests> --gtest_filter=-DistributedCli.* ${MPIEXEC_POSTFLAGS})
  set_tests_properties(distributed.ranks_${_r} PROPERTIES
    ENVIRONMENT "${_mpi_env}" TIMEOUT 600 LABELS distributed PROCESSORS ${_r})
endforeach()

# The command line: `mpiexec -n R isoparam flatten` writes one output, which a one-process
# check compares with the library's one-process flatten (DistributedCli in cli_test.cpp).
if(TARGET isoparam_cli)
  foreach(_r 1 2 3)
    add_test(NAME distributed.cli_flatten_ranks_${_r}
      COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${_r} ${MPIEXEC_PREFLAGS}
              $<TARGET_FILE:isoparam_cli> flatten synthetic:mold:20x60x80 --brick 8 --distributed
              --tolerance 1e-11 -o ${CMAKE_BINARY_DIR}/tests/tmp/mpi_cli_${_r}.ply
              --report ${CMAKE_BINARY_DIR}/tests/tmp/mpi_cli_${_r}.json ${MPIEXEC_POSTFLAGS})
    set_tests_properties(distributed.cli_flatten_ranks_${_r} PROPERTIES
      ENVIRONMENT "${_mpi_env}" TIMEOUT 300 LABELS distributed PROCESSORS ${_r}
      FIXTURES_SETUP mpi_cli)
  endforeach()
  add_test(NAME distributed.cli_matches_one_process
    COMMAND distributed_tests --gtest_filter=DistributedCli.*)
  set_tests_properties(distributed.cli_matches_one_process PROPERTIES
    ENVIRONMENT "${_mpi_env}" TIMEOUT 300 LABELS distributed FIXTURES_REQUIRED mpi_cli)
  # What the distributed flatten does not take is refused, by name, with what to do instead.
  add_test(NAME distributed.cli_refuses_solver
    COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 ${MPIEXEC_PREFLAGS}
            $<TARGET_FILE:isoparam_cli> flatten synthetic:example1 --solver direct
            -o ${CMAKE_BINARY_DIR}/tests/tmp/mpi_refused.obj ${MPIEXEC_POSTFLAGS})
  set_tests_properties(distributed.cli_refuses_solver PROPERTIES
    ENVIRONMENT "${_mpi_env}" TIMEOUT 120 LABELS distributed PROCESSORS 2
    PASS_REGULAR_EXPRESSION "--solver is not supported distributed \\(the solve is hypre")
  # The PLY written in place by every rank: a folder that is not there is one IoError, said
  # once (rank 0), naming the output.
  add_test(NAME distributed.cli_write_error_names_the_output
    COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 ${MPIEXEC_PREFLAGS}
            $<TARGET_FILE:isoparam_cli> flatten synthetic:example1 --brick 4
            -o ${CMAKE_BINARY_DIR}/tests/tmp/no_such_folder/mpi_out.ply ${MPIEXEC_POSTFLAGS})
  set_tests_properties(distributed.cli_write_error_names_the_output PROPERTIES
    ENVIRONMENT "${_mpi_env}" TIMEOUT 120 LABELS distributed PROCESSORS 2
    PASS_REGULAR_EXPRESSION "isoparam: error: cannot create '[^']*no_such_folder/mpi_out.ply': No such file or directory; check that its folder exists")
  # SIGINT / SIGTERM to mpirun, or SIGTERM to one rank, stop every rank (a program without
  # MPI that runs mpiexec and signals it).
  add_executable(mpirun_signal_tests ${CMAKE_CURRENT_SOURCE_DIR}/mpirun_signal_test.cpp)
  target_link_libraries(mpirun_signal_tests PRIVATE isoparam_testing GTest::gtest_main
    isoparam_warnings)
  target_compile_definitions(mpirun_signal_tests PRIVATE
    ISOPARAM_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  add_dependencies(mpirun_signal_tests isoparam_cli)
  add_test(NAME distributed.cli_signals_stop_every_rank COMMAND mpirun_signal_tests)
  set_tests_properties(distributed.cli_signals_stop_every_rank PROPERTIES
    ENVIRONMENT "${_mpi_env}" TIMEOUT 300 LABELS distributed PROCESSORS 2)
  # --component reaches the distributed flatten (the library's message, in the CLI's terms).
  add_test(NAME distributed.cli_component_is_checked
    COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 ${MPIEXEC_PREFLAGS}
            $<TARGET_FILE:isoparam_cli> flatten synthetic:example1 --component 3
            -o ${CMAKE_BINARY_DIR}/tests/tmp/mpi_refused.obj ${MPIEXEC_POSTFLAGS})
  set_tests_properties(distributed.cli_component_is_checked PROPERTIES
    ENVIRONMENT "${_mpi_env}" TIMEOUT 120 LABELS distributed PROCESSORS 2
    PASS_REGULAR_EXPRESSION "component 3 does not exist: the surface at iso [^ ]+ has 1 component, numbered from 0, largest first \\(--component K\\)")
endif()
