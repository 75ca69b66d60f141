#pragma once
// Exceptions thrown by isoparam. Every message says what was wrong, where (file, offset,
// voxel, component) and, where there is one, what the user can do about it.
#include <stdexcept>
#include <string>

namespace isoparam {

/// Bad input data or arguments: malformed headers, NaN voxels, impossible options.
class InvalidInput : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// A file could not be opened, read or written (I/O failure, not bad content).
class IoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The surface does not have the topology a stage needs (e.g. not a disk).
class TopologyError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The caller's progress hook asked to stop.
class Cancelled : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace isoparam
