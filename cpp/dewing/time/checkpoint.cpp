#include "dewing/time/checkpoint.h"

#include <fcntl.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "dewing/common/error.h"

namespace dewing::time {
namespace {
constexpr char kMagic[8] = {'D', 'E', 'W', 'C', 'K', 'P', 'T', '1'};
constexpr char kEnd[8] = {'D', 'E', 'W', 'C', 'K', 'E', 'N', 'D'};

void put_u64(std::string& out, std::uint64_t v) {
  char b[8];
  for (int i = 0; i < 8; ++i) b[i] = char((v >> (8 * i)) & 0xff);
  out.append(b, 8);
}
void put_string(std::string& out, const std::string& s) {
  put_u64(out, s.size());
  out.append(s);
}

struct Reader {
  const std::string& data;
  const std::string& path;
  size_t pos = 0;
  [[noreturn]] void fail(const std::string& why) const {
    throw InvalidArgument("checkpoint " + path + ": " + why);
  }
  void need(size_t n) const {
    if (pos + n > data.size() || pos + n < pos) fail("truncated file");
  }
  std::uint64_t u64() {
    need(8);
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i)
      v |= std::uint64_t(static_cast<unsigned char>(data[pos + i])) << (8 * i);
    pos += 8;
    return v;
  }
  std::string str() {
    const std::uint64_t n = u64();
    if (n > data.size()) fail("truncated file");
    need(size_t(n));
    std::string s = data.substr(pos, size_t(n));
    pos += size_t(n);
    return s;
  }
};
}  // namespace

const MatX& Checkpoint::get(const std::string& name, int rows, int cols) const {
  const auto it = arrays.find(name);
  if (it == arrays.end()) throw InvalidArgument("checkpoint: no entry '" + name + "'");
  const MatX& m = it->second;
  if ((rows >= 0 && m.rows() != rows) || (cols >= 0 && m.cols() != cols)) {
    std::ostringstream os;
    os << "checkpoint: entry '" << name << "' has shape (" << m.rows() << ", " << m.cols()
       << "), expected (" << rows << ", " << cols << ")";
    throw InvalidArgument(os.str());
  }
  if (!m.allFinite()) throw InvalidArgument("checkpoint: entry '" + name + "' contains NaN or inf");
  return m;
}

VecX Checkpoint::vector(const std::string& name, int size) const {
  const MatX& m = get(name);
  if (m.cols() != 1 && m.size() != 0)
    throw InvalidArgument("checkpoint: entry '" + name + "' is not a vector");
  if (size >= 0 && m.size() != size)
    throw InvalidArgument("checkpoint: entry '" + name + "' has " + std::to_string(m.size()) +
                          " values, expected " + std::to_string(size));
  return Eigen::Map<const VecX>(m.data(), m.size());
}

double Checkpoint::scalar(const std::string& name) const { return get(name, 1, 1)(0, 0); }

const std::string& Checkpoint::string(const std::string& name) const {
  const auto it = strings.find(name);
  if (it == strings.end()) throw InvalidArgument("checkpoint: no string '" + name + "'");
  return it->second;
}

void Checkpoint::check_identity(const std::string& kind, const std::string& fingerprint) const {
  const auto k = strings.find("kind");
  if (k == strings.end() || k->second != kind)
    throw InvalidArgument("checkpoint: it belongs to a '" +
                          (k == strings.end() ? std::string("unknown") : k->second) +
                          "' model, not to a '" + kind + "'");
  const auto f = strings.find("fingerprint");
  if (f == strings.end() || f->second != fingerprint)
    throw InvalidArgument("checkpoint: it belongs to another " + kind + " (fingerprint " +
                          (f == strings.end() ? std::string("none") : f->second) +
                          ", this model's " + fingerprint + ")");
}

Checkpoint Checkpoint::extract(const std::string& prefix) const {
  Checkpoint out;
  for (const auto& [k, v] : arrays)
    if (k.compare(0, prefix.size(), prefix) == 0) out.arrays[k.substr(prefix.size())] = v;
  for (const auto& [k, v] : strings)
    if (k.compare(0, prefix.size(), prefix) == 0) out.strings[k.substr(prefix.size())] = v;
  return out;
}

void Checkpoint::merge(const Checkpoint& other, const std::string& prefix) {
  for (const auto& [k, v] : other.arrays) arrays[prefix + k] = v;
  for (const auto& [k, v] : other.strings) strings[prefix + k] = v;
}

void write_checkpoint(const std::string& path, const Checkpoint& c) {
  std::string out(kMagic, 8);
  put_u64(out, c.strings.size());
  for (const auto& [k, v] : c.strings) {
    put_string(out, k);
    put_string(out, v);
  }
  put_u64(out, c.arrays.size());
  for (const auto& [k, m] : c.arrays) {
    put_string(out, k);
    put_u64(out, std::uint64_t(m.rows()));
    put_u64(out, std::uint64_t(m.cols()));
    out.append(reinterpret_cast<const char*>(m.data()), sizeof(double) * size_t(m.size()));
  }
  out.append(kEnd, 8);

  const size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash + 1);
  const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  std::string tmpl = dir + (dir.back() == '/' ? "" : "/") + "." + base + ".XXXXXX";
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  const int fd = mkstemp(name.data());
  if (fd < 0)
    throw Error("checkpoint " + path + ": cannot create a file in " + dir + " (" +
                std::strerror(errno) + ")");
  const std::string tmp(name.data());
  size_t done = 0;
  bool ok = true;
  while (done < out.size()) {
    const ssize_t n = ::write(fd, out.data() + done, out.size() - done);
    if (n <= 0) {
      ok = false;
      break;
    }
    done += size_t(n);
  }
  const int err = ok ? 0 : errno;
  ok = ok && ::fsync(fd) == 0;
  ok = (::close(fd) == 0) && ok;
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = err ? err : errno;
    std::remove(tmp.c_str());
    throw Error("checkpoint " + path + ": writing failed (" + std::strerror(e) +
                "); the earlier file, if any, is unchanged");
  }
  const int dfd = ::open(dir.c_str(), O_RDONLY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

Checkpoint read_checkpoint(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InvalidArgument("checkpoint " + path + ": cannot open the file");
  std::ostringstream ss;
  ss << f.rdbuf();
  const std::string data = ss.str();
  Reader r{data, path};
  if (data.size() < 16 || std::memcmp(data.data(), kMagic, 8) != 0)
    r.fail("not a dewing checkpoint (no DEWCKPT1 header)");
  r.pos = 8;
  Checkpoint c;
  const std::uint64_t ns = r.u64();
  if (ns > data.size()) r.fail("truncated file");
  for (std::uint64_t i = 0; i < ns; ++i) {
    std::string k = r.str();
    c.strings[k] = r.str();
  }
  const std::uint64_t na = r.u64();
  if (na > data.size()) r.fail("truncated file");
  for (std::uint64_t i = 0; i < na; ++i) {
    std::string k = r.str();
    const std::uint64_t rows = r.u64(), cols = r.u64();
    if (rows > data.size() || cols > data.size() || (cols && rows > data.size() / 8 / cols))
      r.fail("truncated file");
    const size_t bytes = size_t(rows * cols) * sizeof(double);
    r.need(bytes);
    MatX m(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
    if (bytes) std::memcpy(m.data(), data.data() + r.pos, bytes);
    r.pos += bytes;
    c.arrays[k] = std::move(m);
  }
  r.need(8);
  if (std::memcmp(data.data() + r.pos, kEnd, 8) != 0 || r.pos + 8 != data.size())
    r.fail("truncated or corrupted file (no DEWCKEND trailer)");
  return c;
}

}  // namespace dewing::time
