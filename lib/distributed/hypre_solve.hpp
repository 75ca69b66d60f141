#pragma once
// The distributed solve of system (6): this rank's rows of it into hypre's IJ matrix and
// vectors, BoomerAMG (HMIS coarsening, extended+i interpolation truncated to 4 entries,
// hybrid symmetric Gauss-Seidel, one V-cycle per application) inside GMRES(30), u and v in
// turn from x. Collective: every rank calls it with its own rows; hypre's errors and a
// caller's stop are agreed across the ranks (collective.hpp).
#include <mpi.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include "collective.hpp"
#include "isoparam/system.hpp"
#include "isoparam/vec.hpp"

namespace isoparam::detail {

struct HypreSolve {
  double setup_seconds = 0.0;  ///< BoomerAMG's and GMRES's setup
  int iterations[2] = {0, 0};  ///< GMRES iterations for u and v
  bool stopped = false;        ///< the ranks agreed to stop (x is then not the solution)
};

/// Throws ResourceError when this hypre's indices cannot number `rows` unknowns.
void check_hypre_rows(std::uint64_t rows);

/// Solves the rows row0 .. row0 + n - 1 of (6) held by this rank (row(r): its r-th row,
/// columns global) to relative residual `tolerance` within max_it iterations per column,
/// from and into x (n pairs). With cancel active, the ranks agree at every preconditioner
/// call whether to stop, and GMRES runs one restart cycle (30 iterations) per call.
HypreSolve solve_with_hypre(MPI_Comm comm, std::uint64_t row0, std::size_t n,
                            const std::function<const SystemRow&(std::size_t)>& row,
                            double tolerance, int max_it, std::vector<Vec2>& x,
                            CollectiveCancel& cancel);

}  // namespace isoparam::detail
