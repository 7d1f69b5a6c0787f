#pragma once
/// \file error.h
/// Errors raised by dewing. Every failure a user can cause or act on is a dewing::Error (or a
/// subclass) with a message that says what went wrong and, where known, what to change.
#include <stdexcept>
#include <string>

namespace dewing {

/// Base class of every exception dewing throws.
class Error : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

/// Bad input: the message names the argument (mapped to Python's ValueError).
class InvalidArgument : public Error {
public:
  using Error::Error;
};

/// A nonlinear solve that did not converge (Newton, a time step).
class ConvergenceError : public Error {
public:
  using Error::Error;
};

/// The structure lost stability: the tangent became indefinite (a slack or wrinkled membrane,
/// or an electromechanical instability). `voltage` is the voltage at which it was detected (V).
class InstabilityError : public Error {
public:
  InstabilityError(const std::string& what, double voltage) : Error(what), voltage_(voltage) {}
  double voltage() const { return voltage_; }

private:
  double voltage_;
};

}  // namespace dewing
