#pragma once
// Typed errors. Every failure that reaches a user is one of these; the CLI maps each kind to an
// exit status (InvalidArgument 2, InvalidData 3, IoError 4) and prints what() on one line.
#include <stdexcept>
#include <string>

namespace voxrig {

/// Base of every voxrig error.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A parameter outside its documented range, or options that contradict each other.
class InvalidArgument : public Error {
 public:
  using Error::Error;
};

/// Input data that cannot be processed: malformed files, sizes that disagree, empty objects.
class InvalidData : public Error {
 public:
  using Error::Error;
};

/// A file that cannot be opened, read or written.
class IoError : public Error {
 public:
  using Error::Error;
};

/// Thrown by a long-running step when its Progress hook asked to stop.
class Cancelled : public Error {
 public:
  Cancelled() : Error("cancelled") {}
};

}  // namespace voxrig
