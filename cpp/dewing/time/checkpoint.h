#pragma once
/// \file checkpoint.h
/// The one checkpoint format of every model and run: named float64 arrays and named strings.
/// On file (docs/architecture.md): the magic "DEWCKPT1", the strings, the arrays (name, rows,
/// cols, column-major values) and a closing "DEWCKEND", all little-endian. Files are written
/// to a temporary file in the same folder, flushed to disk and renamed over the old one, so a
/// reader (or a run killed at any instant) sees either the old file or the new one whole.
#include <map>
#include <string>

#include "dewing/common/types.h"

namespace dewing::time {

struct Checkpoint {
  std::map<std::string, MatX> arrays;
  std::map<std::string, std::string> strings;

  void set(const std::string& name, const MatX& value) { arrays[name] = value; }
  void set_vector(const std::string& name, const VecX& value) { arrays[name] = value; }
  void set_scalar(const std::string& name, double value) {
    arrays[name] = MatX::Constant(1, 1, value);
  }
  void set_string(const std::string& name, const std::string& value) { strings[name] = value; }
  bool has(const std::string& name) const { return arrays.count(name) > 0; }

  /// The array `name`; InvalidArgument naming it (and `what`, the reader) when absent, of
  /// another shape (rows/cols < 0: any), or holding NaN or inf.
  const MatX& get(const std::string& name, int rows = -1, int cols = -1) const;
  VecX vector(const std::string& name, int size = -1) const;
  double scalar(const std::string& name) const;
  const std::string& string(const std::string& name) const;

  /// InvalidArgument unless strings "kind" and "fingerprint" equal these (naming the mismatch).
  void check_identity(const std::string& kind, const std::string& fingerprint) const;
  /// Entries whose names start with `prefix`, with it removed (and the reverse).
  Checkpoint extract(const std::string& prefix) const;
  void merge(const Checkpoint& other, const std::string& prefix);
};

/// Write atomically (see the file comment). Throws dewing::Error naming the path on failure,
/// leaving any earlier file in place.
void write_checkpoint(const std::string& path, const Checkpoint& checkpoint);
/// Read a file of write_checkpoint. InvalidArgument naming the path on a missing, truncated
/// or foreign file.
Checkpoint read_checkpoint(const std::string& path);

}  // namespace dewing::time
