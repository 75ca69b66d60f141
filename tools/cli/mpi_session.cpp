#include "mpi_session.hpp"

#include "signals.hpp"

#include <cstdlib>
#include <initializer_list>

#ifdef ISOPARAM_MPI
#include <mpi.h>
#endif

namespace isoparam::cli {
namespace {
int g_ranks = 1, g_rank = 0;

#ifdef ISOPARAM_MPI
bool g_started = false;

// Open MPI's, MPICH's (Hydra) and PMIx's launchers set one of these in every rank.
bool launched_by_mpirun() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(v)) return true;
  return false;
}
#endif
}  // namespace

MpiSession::MpiSession(int& argc, char**& argv) {
#ifdef ISOPARAM_MPI
  if (!launched_by_mpirun()) return;
  MPI_Init(&argc, &argv);
  g_started = true;
  MPI_Comm_size(MPI_COMM_WORLD, &g_ranks);
  MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
#else
  (void)argc;
  (void)argv;
#endif
}

MpiSession::~MpiSession() {
#ifdef ISOPARAM_MPI
  if (g_started) MPI_Finalize();
#endif
}

void adopt_job_signal() {
#ifdef ISOPARAM_MPI
  if (!g_started) return;
  int mine = received_signal(), job = 0;
  MPI_Allreduce(&mine, &job, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  if (job != 0) note_signal(job);
#endif
}

int mpi_ranks() { return g_ranks; }
int mpi_rank() { return g_rank; }
bool mpi_started() {
#ifdef ISOPARAM_MPI
  return g_started;
#else
  return false;
#endif
}

}  // namespace isoparam::cli
