// The three kinds of error exclone throws (STYLE.md §7):
//  - InvalidInputError: a broken precondition or malformed input data
//    (degenerate mesh, mismatched sizes, NaNs);
//  - IoError: a file that cannot be opened, read, parsed or written; the
//    message names the file and, where known, the line or byte offset;
//  - SolverError: a numerical method that cannot produce a result at all
//    (singular system). Non-convergence is reported in a Summary instead.
// Libraries never exit(); only apps/ catch these and turn them into exit
// codes.
#pragma once

#include <stdexcept>
#include <string>

namespace exclone {

/// Base of every exclone exception.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A precondition or input-data problem.
class InvalidInputError : public Error {
 public:
  using Error::Error;
};

/// A file that cannot be read, parsed or written.
class IoError : public Error {
 public:
  using Error::Error;
};

/// A numerical failure that leaves no usable result.
class SolverError : public Error {
 public:
  using Error::Error;
};

}  // namespace exclone
