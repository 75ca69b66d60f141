// Errors and messages across ranks for the distributed stage: local work that may throw is
// run by collectively(), which lets every rank know whether any failed and then throws the
// lowest failing rank's error on all of them, so no rank waits forever in a collective.
#pragma once

#include <mpi.h>

#include <climits>
#include <cstdint>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "isoparam/error.hpp"
#include "isoparam/progress.hpp"

namespace isoparam::detail {

enum class ErrorKind : int { None = 0, Invalid, Io, Topology, Resource, Cancelled, Other };

[[noreturn]] inline void throw_kind(ErrorKind k, const std::string& msg) {
  switch (k) {
    case ErrorKind::Invalid: throw InvalidInput(msg);
    case ErrorKind::Io: throw IoError(msg);
    case ErrorKind::Topology: throw TopologyError(msg);
    case ErrorKind::Resource: throw ResourceError(msg);
    case ErrorKind::Cancelled: throw Cancelled(msg);
    default: throw std::runtime_error(msg);
  }
}

/// Runs f() on this rank; collective: throws on every rank if it threw on any.
template <class F>
void collectively(MPI_Comm comm, F&& f) {
  ErrorKind kind = ErrorKind::None;
  std::string msg;
  try {
    f();
  } catch (const InvalidInput& e) {
    kind = ErrorKind::Invalid, msg = e.what();
  } catch (const IoError& e) {
    kind = ErrorKind::Io, msg = e.what();
  } catch (const TopologyError& e) {
    kind = ErrorKind::Topology, msg = e.what();
  } catch (const ResourceError& e) {
    kind = ErrorKind::Resource, msg = e.what();
  } catch (const Cancelled& e) {
    kind = ErrorKind::Cancelled, msg = e.what();
  } catch (const std::exception& e) {
    kind = ErrorKind::Other, msg = e.what();
  } catch (...) {
    kind = ErrorKind::Other, msg = "unknown error";
  }
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  int mine = kind == ErrorKind::None ? INT_MAX : rank, first = INT_MAX;
  MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm);
  if (first == INT_MAX) return;
  int k = static_cast<int>(kind), len = static_cast<int>(msg.size());
  MPI_Bcast(&k, 1, MPI_INT, first, comm);
  MPI_Bcast(&len, 1, MPI_INT, first, comm);
  msg.resize(static_cast<std::size_t>(len));
  MPI_Bcast(msg.data(), len, MPI_CHAR, first, comm);
  throw_kind(static_cast<ErrorKind>(k), msg);
}

/// The caller's progress hook (progress.hpp) on every rank, agreed: stop_agreed() polls
/// this rank's hook and learns, in one allreduce, whether any rank's hook has asked to stop
/// (returned false or threw), so every rank stops at the same point and none is left in a
/// collective. Without a hook nothing is polled or exchanged: the hook is given on every
/// rank or on none (the options are the same on all).
class CollectiveCancel {
 public:
  CollectiveCancel(MPI_Comm comm, ProgressHook hook) : comm_(comm), hook_(std::move(hook)) {}
  bool active() const { return static_cast<bool>(hook_); }
  /// Collective (when active): whether any rank's hook has asked to stop, by now.
  bool stop_agreed(std::string_view stage, double fraction) {
    if (!hook_) return false;
    if (!asked_) {
      try {
        asked_ = !hook_(stage, fraction);
      } catch (...) {
        asked_ = true;
      }
    }
    int rank = 0;
    MPI_Comm_rank(comm_, &rank);
    int mine = asked_ ? rank : INT_MAX, first = INT_MAX;
    MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm_);
    if (first == INT_MAX) return false;
    first_ = first;
    return true;
  }
  /// Collective (when active): throws Cancelled on every rank if stop_agreed().
  void check(std::string_view stage, double fraction) {
    if (stop_agreed(stage, fraction)) throw_cancelled(stage);
  }
  [[noreturn]] void throw_cancelled(std::string_view stage) const {
    throw Cancelled("cancelled during " + std::string(stage) + " (rank " +
                    std::to_string(first_) + "'s progress hook asked to stop; every rank " +
                    "stopped there)");
  }

 private:
  MPI_Comm comm_;
  ProgressHook hook_;
  bool asked_ = false;
  int first_ = -1;
};

inline int comm_rank(MPI_Comm comm) {
  int r = 0;
  MPI_Comm_rank(comm, &r);
  return r;
}
inline int comm_size(MPI_Comm comm) {
  int r = 0;
  MPI_Comm_size(comm, &r);
  return r;
}

/// MPI_Gatherv of a trivially copyable array to `root` (bytes; counts must fit an int), into
/// a vector of the same type (a mesh's MeshArray or a std::vector).
template <class T, class A>
std::vector<T, A> gather_all(MPI_Comm comm, const std::vector<T, A>& mine, int root,
                             std::uint64_t* bytes_sent = nullptr) {
  const int n = comm_size(comm), rank = comm_rank(comm);
  const std::uint64_t my_bytes = mine.size() * sizeof(T);
  if (my_bytes > static_cast<std::uint64_t>(INT_MAX))
    throw ResourceError("distributed: a rank's part of a gather is over 2 GiB; use more ranks");
  int count = static_cast<int>(my_bytes);
  std::vector<int> counts(rank == root ? n : 0), offsets(rank == root ? n : 0);
  MPI_Gather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, root, comm);
  std::vector<T, A> all;
  if (rank == root) {
    std::int64_t total = 0;
    for (int r = 0; r < n; ++r) {
      offsets[r] = static_cast<int>(total);
      total += counts[r];
    }
    all.resize(static_cast<std::size_t>(total) / sizeof(T));
  }
  MPI_Gatherv(mine.data(), count, MPI_BYTE, all.data(), counts.data(), offsets.data(), MPI_BYTE,
              root, comm);
  if (bytes_sent && rank != root) *bytes_sent += my_bytes;
  return all;
}

/// MPI_Bcast of a trivially copyable array from `root` (its size first).
template <class T>
void broadcast(MPI_Comm comm, std::vector<T>& v, int root) {
  std::uint64_t n = v.size();
  MPI_Bcast(&n, 1, MPI_UINT64_T, root, comm);
  v.resize(n);
  MPI_Bcast(v.data(), static_cast<int>(n * sizeof(T)), MPI_BYTE, root, comm);
}

}  // namespace isoparam::detail
