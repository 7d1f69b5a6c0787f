// The one numpy <-> Eigen conversion header of the bindings (STYLE.md point 3). Every binding
// file includes this and nothing else for arrays.
//
// Ownership: arguments arrive as Eigen objects *by value or const reference*, which pybind11
// fills by copying the numpy array (a float64 array of the right shape converts; anything else
// raises TypeError before C++ runs, and the Python layer has validated it first). Results are
// returned as new numpy arrays that own a copy of the C++ data: the solvers reallocate their
// states every step, so views into them would dangle. The copies are of states and histories
// (O(cells)), small against the work of a step.
#pragma once
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
