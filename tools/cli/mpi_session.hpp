// MPI in the command-line program (built with -DISOPARAM_MPI=ON): started only when the
// program was launched by mpirun / mpiexec (their environment says so), so a plain run of an
// MPI build never touches MPI. Under mpirun with more than one rank, `flatten` runs
// distributed (cmd_flatten.cpp) and the other commands refuse.
#pragma once

namespace isoparam::cli {

/// MPI_Init in the constructor when launched under mpirun, MPI_Finalize in the destructor.
class MpiSession {
 public:
  MpiSession(int& argc, char**& argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
};

/// The ranks of MPI_COMM_WORLD (1 without MPI or without mpirun) and this process's rank.
int mpi_ranks();
int mpi_rank();
/// Whether MPI was started (an MPI build launched by mpirun, with any number of ranks).
bool mpi_started();
/// Collective over MPI_COMM_WORLD, when every rank stops with Cancelled: the signal some
/// rank received (the largest number) becomes this rank's received_signal() too, so every
/// rank exits with the interrupted status even where the signal itself did not arrive.
void adopt_job_signal();

}  // namespace isoparam::cli
