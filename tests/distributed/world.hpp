// This process's rank and the rank count of MPI_COMM_WORLD, for the distributed tests (they
// run under mpiexec -n 1..4, see CMakeLists.txt).
#pragma once

#include <mpi.h>

namespace isoparam::test {

inline int rank_of() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

inline int ranks_of() {
  int r = 0;
  MPI_Comm_size(MPI_COMM_WORLD, &r);
  return r;
}

}  // namespace isoparam::test
