#pragma once
/// \file fingerprint.h
/// Fingerprints identify a model (its sizes and parameters) in checkpoints and snapshots, so
/// that one model's state is refused by another.
#include <cstdint>
#include <cstdio>
#include <sstream>
#include <string>

#include "dewing/common/types.h"

namespace dewing {

/// FNV-1a (64 bit) of `text`, as 16 hex digits.
inline std::string fingerprint_hash(const std::string& text) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

/// Accumulates values with full precision into the text that is hashed.
class FingerprintBuilder {
public:
  FingerprintBuilder& add(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.17g;", v);
    text_ += b;
    return *this;
  }
  FingerprintBuilder& add(const std::string& s) {
    text_ += s + ";";
    return *this;
  }
  FingerprintBuilder& add(const VecX& v) {
    add(double(v.size()));
    for (Eigen::Index i = 0; i < v.size(); ++i) add(v(i));
    return *this;
  }
  std::string hash() const { return fingerprint_hash(text_); }

private:
  std::string text_;
};

}  // namespace dewing
