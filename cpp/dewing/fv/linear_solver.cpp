#include "dewing/fv/linear_solver.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <type_traits>

#include "dewing/common/error.h"

#if defined(__SSE__) || defined(_M_X64)
#include <xmmintrin.h>
#define DEWING_HAVE_MXCSR 1
#endif

namespace dewing::fv {
namespace {
// Flush single-precision denormals to zero while a guard lives (in this thread). The V-cycle's
// vectors decay by many orders of magnitude towards the far field, and arithmetic on denormal
// floats is ~100x slower on x86; OpenMP's worker threads do not inherit the setting, so every
// parallel region sets it too. The same flushing in every thread keeps the results independent
// of the thread count.
class FlushDenormals {
public:
#ifdef DEWING_HAVE_MXCSR
  FlushDenormals() : saved_(_mm_getcsr()) { _mm_setcsr(saved_ | 0x8040); }  // FTZ | DAZ
  ~FlushDenormals() { _mm_setcsr(saved_); }

private:
  unsigned saved_;
#endif
};

// Vector kernels of GMRES, parallel over a fixed number of chunks whose partial sums are added
// in order: the results are the same for any number of threads.
constexpr int kChunks = 16;
// Block rows from which a loop runs in parallel (below, the threads' start-up costs more than
// they save): a block product's rows, and a vector operation's (4 numbers a row).
constexpr int kParallelRows = 1000;
constexpr int kParallelVectorRows = 5000;
inline Eigen::Index chunk_begin(Eigen::Index n, int k) { return n * k / kChunks; }

double dot(const VecX& a, const VecX& b) {
  const Eigen::Index n = a.size();
  double part[kChunks];
#pragma omp parallel for schedule(static) if (n > 20000)
  for (int k = 0; k < kChunks; ++k) {
    const Eigen::Index i0 = chunk_begin(n, k), len = chunk_begin(n, k + 1) - i0;
    part[k] = a.segment(i0, len).dot(b.segment(i0, len));
  }
  double s = 0;
  for (int k = 0; k < kChunks; ++k) s += part[k];
  return s;
}

void axpy(double alpha, const VecX& x, VecX& y) {  // y += alpha x
  const Eigen::Index n = x.size();
#pragma omp parallel for schedule(static) if (n > 20000)
  for (int k = 0; k < kChunks; ++k) {
    const Eigen::Index i0 = chunk_begin(n, k), len = chunk_begin(n, k + 1) - i0;
    y.segment(i0, len) += alpha * x.segment(i0, len);
  }
}
void scale(double alpha, const VecX& x, VecX& y) {  // y = alpha x
  const Eigen::Index n = x.size();
  y.resize(n);
#pragma omp parallel for schedule(static) if (n > 20000)
  for (int k = 0; k < kChunks; ++k) {
    const Eigen::Index i0 = chunk_begin(n, k), len = chunk_begin(n, k + 1) - i0;
    y.segment(i0, len) = alpha * x.segment(i0, len);
  }
}
// A no-fill level's smoothing step: sweep(p) over each partition in parallel, then row(i)
// for every row once all partitions are done (the dropped couplings read across them), with
// denormals flushed in every thread. The partitions are fixed: thread-count independent.
// for (i < n) f(i), in parallel if `parallel`, with denormals flushed in every thread (the
// single-precision work of the cycle; see FlushDenormals).
template <class F>
void float_loop(int n, bool parallel, F&& f) {
#pragma omp parallel if (parallel)
  {
    const FlushDenormals ftz;
#pragma omp for schedule(static)
    for (int i = 0; i < n; ++i) f(i);
  }
}

template <class Sweep, class Row>
void partitions_then_rows(int parts, int n, Sweep&& sweep, Row&& row) {
#pragma omp parallel if (parts > 1)
  {
    const FlushDenormals ftz;
#pragma omp for schedule(static)
    for (int p = 0; p < parts; ++p) sweep(p);
#pragma omp for schedule(static)
    for (int i = 0; i < n; ++i) row(i);
  }
}
}  // namespace

BlockIluGmres::BlockIluGmres(const SpMat& p, const MultigridOptions& mg,
                             const BlockIluGmres* same_pattern)
    : pre_smoothing_(mg.pre_smoothing), cycle_(mg.cycle) {
  if (p.rows() % 4 != 0 || p.rows() != p.cols())
    throw InvalidArgument("block ILU: the matrix must be square with 4x4 blocks");
  if (mg.levels < 1) throw InvalidArgument("block ILU: multigrid levels must be >= 1");
  if (mg.cycle < 1 || mg.cycle > 2) throw InvalidArgument("block ILU: the cycle must be 1 or 2");
  Level l0;
  l0.n = int(p.rows() / 4);
  const int n = l0.n;
  if (same_pattern && same_pattern->levels_[0].n == n &&
      same_pattern->value_map_.size() == size_t(p.nonZeros())) {
    const Level& s = same_pattern->levels_[0];
    l0.row_start = s.row_start;
    l0.col = s.col;
    l0.diag = s.diag;
    value_map_ = same_pattern->value_map_;
  } else {
    std::vector<std::vector<int>> cols(n);
    for (int c = 0; c < p.outerSize(); c += 4)
      for (SpMat::InnerIterator it(p, c); it; ++it)
        if (it.row() % 4 == 0) cols[it.row() / 4].push_back(c / 4);
    l0.row_start.assign(n + 1, 0);
    l0.diag.assign(n, -1);
    for (int i = 0; i < n; ++i) {
      std::sort(cols[i].begin(), cols[i].end());
      l0.row_start[i + 1] = l0.row_start[i] + int(cols[i].size());
      for (int j : cols[i]) {
        if (j == i) l0.diag[i] = int(l0.col.size());
        l0.col.push_back(j);
      }
      if (l0.diag[i] < 0) throw InvalidArgument("block ILU: a diagonal block is missing");
    }
    auto find = [&](int bi, int bj) {
      const auto b = l0.col.begin() + l0.row_start[bi], e = l0.col.begin() + l0.row_start[bi + 1];
      const auto it = std::lower_bound(b, e, bj);
      if (it == e || *it != bj) throw InvalidArgument("block ILU: the pattern is not 4x4 blocks");
      return int(it - l0.col.begin());
    };
    value_map_.resize(p.nonZeros());
    for (int c = 0; c < p.outerSize(); ++c)
      for (SpMat::InnerIterator it(p, c); it; ++it) {
        const int k = int(&it.value() - p.valuePtr());
        value_map_[k] = 16 * find(int(it.row() / 4), c / 4) + 4 * (c % 4) + int(it.row() % 4);
      }
  }
  l0.a.assign(l0.col.size(), Block::Zero());
  const bool by_values = mg.strength > 0 || mg.coarse_strength > 0;
  if (by_values) copy_values(p, l0);  // the values decide the aggregates
  levels_.push_back(std::move(l0));
  while (int(levels_.size()) < mg.levels && levels_.back().n > mg.coarsest_rows) {
    const bool coarse = levels_.size() > 1 && mg.coarse_strength >= 0;
    Level next = coarsen(levels_.back(), coarse ? mg.coarse_strength : mg.strength);
    if (next.n >= levels_.back().n) {  // nothing left to aggregate (no neighbours)
      levels_.back().aggregate.clear();
      break;
    }
    if (by_values) levels_.back().galerkin(next);  // the values the next coarsening measures
    levels_.push_back(std::move(next));
  }
  for (size_t k = 0; k < levels_.size(); ++k) {
    auto& l = levels_[k];
    l.diag_inverse.assign(l.n, Block::Zero());
    // Without coarse levels nothing carries the dropped coupling: plain ILU(0) then. Levels
    // with a coarser one below and enough rows to share are partitioned.
    const bool partitioned = k + 1 < levels_.size() && (k == 0 || l.n >= 2000);
    l.set_partitions(partitioned ? std::max(1, mg.smoother_partitions) : 1,
                     mg.strength > 0 ? mg.partition_window : 0.0);
    if (mg.fused_smoothing) l.detect_no_fill();
    if (!l.no_fill) l.lu = l.a;
  }
  work_b_.resize(levels_.size());
  work_x_.resize(levels_.size());
  work_r_.resize(levels_.size());
  work_d_.resize(levels_.size());
  work_e_.resize(levels_.size());
  work_c_.resize(levels_.size());
}

BlockIluGmres::Level BlockIluGmres::coarsen(Level& fine, double strength) {
  const int n = fine.n;
  std::vector<int> group(n, -1);
  int ng = 0;
  // Strong couplings (all of them when strength is 0 or the row has no values).
  std::vector<char> strong(fine.col.size(), 1);
  auto coupling = [&](int i, int q) {  // max_k |A_ij(k,k) / A_ii(k,k)|
    const Block& d = fine.a[fine.diag[i]];
    double s = 0;
    for (int k = 0; k < 4; ++k)
      if (d(k, k) != 0) s = std::max(s, std::abs(fine.a[q](k, k) / d(k, k)));
    return s;
  };
  if (strength > 0)
    for (int i = 0; i < n; ++i) {
      double smax = 0;
      for (int q = fine.row_start[i]; q < fine.row_start[i + 1]; ++q)
        if (fine.col[q] != i) smax = std::max(smax, coupling(i, q));
      if (!(smax > 0)) continue;
      for (int q = fine.row_start[i]; q < fine.row_start[i + 1]; ++q)
        if (fine.col[q] != i) strong[q] = coupling(i, q) >= strength * smax;
    }
  auto neighbours = [&](int i, auto&& f) {
    for (int q = fine.row_start[i]; q < fine.row_start[i + 1]; ++q)
      if (fine.col[q] != i && strong[q]) f(fine.col[q]);
  };
  for (int i = 0; i < n; ++i) {  // a row with all its neighbours still free
    if (group[i] >= 0) continue;
    bool free = true;
    neighbours(i, [&](int j) { free = free && group[j] < 0; });
    if (!free) continue;
    group[i] = ng;
    neighbours(i, [&](int j) { group[j] = ng; });
    ++ng;
  }
  for (int i = 0; i < n; ++i) {  // stragglers join a neighbouring aggregate
    if (group[i] >= 0) continue;
    neighbours(i, [&](int j) {
      if (group[i] < 0 && group[j] >= 0) group[i] = group[j];
    });
    for (int q = fine.row_start[i]; q < fine.row_start[i + 1] && group[i] < 0; ++q)
      if (group[fine.col[q]] >= 0) group[i] = group[fine.col[q]];  // else any neighbour's
    if (group[i] < 0) group[i] = ng++;
  }
  Level c;
  c.n = ng;
  std::vector<std::vector<int>> cols(ng);
  for (int i = 0; i < n; ++i)
    for (int q = fine.row_start[i]; q < fine.row_start[i + 1]; ++q)
      cols[group[i]].push_back(group[fine.col[q]]);
  c.row_start.assign(ng + 1, 0);
  c.diag.assign(ng, -1);
  for (int I = 0; I < ng; ++I) {
    auto& cc = cols[I];
    std::sort(cc.begin(), cc.end());
    cc.erase(std::unique(cc.begin(), cc.end()), cc.end());
    c.row_start[I + 1] = c.row_start[I] + int(cc.size());
    for (int J : cc) {
      if (J == I) c.diag[I] = int(c.col.size());
      c.col.push_back(J);
    }
  }
  fine.aggregate = group;
  fine.coarse_block.resize(fine.col.size());
  for (int i = 0; i < n; ++i)
    for (int q = fine.row_start[i]; q < fine.row_start[i + 1]; ++q) {
      const int I = group[i], J = group[fine.col[q]];
      const auto b = c.col.begin() + c.row_start[I], e = c.col.begin() + c.row_start[I + 1];
      fine.coarse_block[q] = int(std::lower_bound(b, e, J) - c.col.begin());
    }
  c.a.assign(c.col.size(), Block::Zero());
  // The same maps by the coarse level: its rows' fine rows, its blocks' fine blocks.
  const auto invert = [](const std::vector<int>& to, int m, std::vector<int>& start,
                         std::vector<int>& from) {
    start.assign(m + 1, 0);
    for (int t : to) ++start[t + 1];
    for (int k = 0; k < m; ++k) start[k + 1] += start[k];
    from.resize(to.size());
    std::vector<int> next(start.begin(), start.end() - 1);
    for (size_t k = 0; k < to.size(); ++k) from[next[to[k]]++] = int(k);
  };
  invert(fine.aggregate, ng, fine.member_start, fine.members);
  invert(fine.coarse_block, int(c.col.size()), fine.source_start, fine.sources);
  return c;
}

void BlockIluGmres::Level::galerkin(Level& c) const {
  const int nb = int(c.col.size());
#pragma omp parallel for schedule(static) if (nb > 4 * kParallelRows)
  for (int b = 0; b < nb; ++b) {
    Block s = Block::Zero();
    for (int k = source_start[b]; k < source_start[b + 1]; ++k) s += a[sources[k]];
    c.a[b] = s;
  }
}

void BlockIluGmres::Level::restrict_to(const Eigen::VectorXf& r, Eigen::VectorXf& bc) const {
  const int nc = int(member_start.size()) - 1;
  bc.resize(4 * nc);
  float_loop(nc, n > kParallelVectorRows, [&](int c) {
    Eigen::Vector4f s = Eigen::Vector4f::Zero();
    for (int k = member_start[c]; k < member_start[c + 1]; ++k) s += r.segment<4>(4 * members[k]);
    bc.segment<4>(4 * c) = s;
  });
}

void BlockIluGmres::Level::prolong_add(const Eigen::VectorXf& xc, Eigen::VectorXf& x) const {
  float_loop(n, n > kParallelVectorRows,
             [&](int i) { x.segment<4>(4 * i) += xc.segment<4>(4 * aggregate[i]); });
}

std::vector<int> BlockIluGmres::partition_starts(int level) const {
  return levels_.at(level).part_start;
}

std::vector<int> BlockIluGmres::level_sizes() const {
  std::vector<int> s;
  for (const auto& l : levels_) s.push_back(l.n);
  return s;
}

void BlockIluGmres::Level::set_partitions(int parts, double window) {
  parts = std::min(parts, n);
  part_start.resize(parts + 1);
  for (int p = 0; p <= parts; ++p) part_start[p] = int((long long)n * p / parts);
  if (parts > 1 && window > 0) {
    // dropped[c]: the coupling strength that a cut before row c drops, the sum of
    // s_ij = max_k |A_ij(k,k) / A_ii(k,k)| (the aggregation's measure) over the blocks with
    // min(i, j) < c <= max(i, j): a difference array over the blocks, summed up.
    std::vector<double> dropped(n + 1, 0.0);
    for (int i = 0; i < n; ++i) {
      const Block& d = a[diag[i]];
      for (int q = row_start[i]; q < row_start[i + 1]; ++q) {
        if (col[q] == i) continue;
        double s = 0;
        for (int k = 0; k < 4; ++k)
          if (d(k, k) != 0) s = std::max(s, std::abs(a[q](k, k) / d(k, k)));
        dropped[std::min(i, col[q]) + 1] += s;
        dropped[std::max(i, col[q]) + 1] -= s;
      }
    }
    for (int c = 1; c <= n; ++c) dropped[c] += dropped[c - 1];
    // Each cut where dropped[c] (1 + |c - even| / reach) is least, reach = window n / parts:
    // a cut moves from its even place only where it drops less by more than the imbalance it
    // causes, to half the coupling at the window's edge (the nearest among equals; no values:
    // the even cuts).
    const double reach = std::max(1.0, window * n / parts);
    for (int p = 1; p < parts; ++p) {
      const int even = part_start[p];
      int best = even;
      double best_cost = dropped[even];
      const int lo = std::max(part_start[p - 1] + 1, even - int(reach));
      for (int c = lo; c <= even + int(reach) && c < n; ++c) {
        const double cost = dropped[c] * (1 + std::abs(c - even) / reach);
        if (cost < best_cost) {
          best = c;
          best_cost = cost;
        }
      }
      part_start[p] = best;
    }
  }
  lower_begin.resize(n);
  upper_end.resize(n);
  for (int p = 0; p < parts; ++p)
    for (int i = part_start[p]; i < part_start[p + 1]; ++i) {
      int q = row_start[i];
      while (col[q] < part_start[p]) ++q;
      lower_begin[i] = q;
      q = row_start[i + 1];
      while (q > row_start[i] && col[q - 1] >= part_start[p + 1]) --q;
      upper_end[i] = q;
    }
}

void BlockIluGmres::Level::detect_no_fill() {
  // Row i's elimination subtracts L_ik U_kj for every lower k and upper j of row k; without
  // fill only j = i (the pivot) lies in row i's pattern, i.e. no triangle i-k-j in the graph.
  no_fill = false;
  std::vector<int> tr(col.size(), -1), mark(n, -1);
  for (int i = 0; i < n; ++i) {
    for (int q = lower_begin[i]; q < upper_end[i]; ++q) mark[col[q]] = i;
    for (int q = lower_begin[i]; q < diag[i]; ++q) {
      const int k = col[q];
      for (int r = diag[k] + 1; r < upper_end[k]; ++r) {
        if (col[r] == i)
          tr[q] = r;
        else if (mark[col[r]] == i)
          return;
      }
      if (tr[q] < 0) return;  // no block (k, i): keep the general factor
    }
  }
  transpose_block = std::move(tr);
  lower_start.assign(n + 1, 0);
  for (int i = 0; i < n; ++i) lower_start[i + 1] = lower_start[i] + (diag[i] - lower_begin[i]);
  lower_f.resize(lower_start[n]);
  no_fill = true;
}

bool BlockIluGmres::Level::factorize_rows(int begin, int end) {
  if (no_fill) {  // L_ik = A_ik D_k^-1 and the pivots D_i = A_ii - sum_k L_ik A_ki
    for (int i = begin; i < end; ++i) {
      Block d = a[diag[i]];
      for (int q = lower_begin[i]; q < diag[i]; ++q) {
        const Block l = a[q] * diag_inverse[col[q]];
        lower_f[lower_start[i] + q - lower_begin[i]] = l.cast<float>();
        d -= l * a[transpose_block[q]];
      }
      Eigen::FullPivLU<Block> lu_d(d);
      if (!lu_d.isInvertible()) return false;
      diag_inverse[i] = lu_d.inverse();
    }
    return true;
  }
  // ILU(0) of the diagonal block of rows/columns [begin, end): `pos` maps a column of the
  // current row to its block.
  std::vector<int> pos(end - begin, -1);
  for (int i = begin; i < end; ++i) {
    for (int q = lower_begin[i]; q < upper_end[i]; ++q) {
      lu[q] = a[q];
      pos[col[q] - begin] = q;
    }
    for (int q = lower_begin[i]; q < diag[i]; ++q) {
      const int k = col[q];
      lu[q] = lu[q] * diag_inverse[k];
      for (int r = diag[k] + 1; r < upper_end[k]; ++r) {
        const int j = pos[col[r] - begin];
        if (j >= 0) lu[j] -= lu[q] * lu[r];
      }
    }
    Eigen::FullPivLU<Block> d(lu[diag[i]]);
    if (!d.isInvertible()) return false;
    diag_inverse[i] = d.inverse();
    for (int q = lower_begin[i]; q < upper_end[i]; ++q) pos[col[q] - begin] = -1;
  }
  return true;
}

void BlockIluGmres::Level::store_factors_f() {
  lu_f.resize(no_fill ? 0 : lu.size());
  diag_inverse_f.resize(diag_inverse.size());
  float_loop(int(lu_f.size()), lu_f.size() > 4 * kParallelRows,
             [&](int q) { lu_f[q] = lu[q].cast<float>(); });
  float_loop(n, n > kParallelRows,
             [&](int i) { diag_inverse_f[i] = diag_inverse[i].cast<float>(); });
}

void BlockIluGmres::copy_values(const SpMat& a, Level& l0) const {
  const double* v = a.valuePtr();
  const int nv = int(value_map_.size());
#pragma omp parallel if (l0.n > kParallelRows)
  {
#pragma omp for schedule(static)
    for (int q = 0; q < int(l0.a.size()); ++q) l0.a[q].setZero();
#pragma omp for schedule(static)
    for (int k = 0; k < nv; ++k) l0.a[value_map_[k] / 16].data()[value_map_[k] % 16] = v[k];
  }
}

bool BlockIluGmres::factorize(const SpMat& a) {
  if (a.nonZeros() != Eigen::Index(value_map_.size()))
    throw InvalidArgument("block ILU: the matrix pattern changed");
  // Every loop below runs in parallel, each result computed as by one thread (per block,
  // per row or per partition, sums in a fixed order): the same bits for any thread count.
  Level& l0 = levels_[0];
  copy_values(a, l0);
  scaled_ = scale_next_;
  if (scaled_) {
    left_.resize(l0.n);
    left_inverse_.resize(l0.n);
    int singular = 0;
#pragma omp parallel for schedule(static) reduction(+ : singular) if (l0.n > kParallelRows)
    for (int i = 0; i < l0.n; ++i) {
      const Eigen::FullPivLU<Block> d(l0.a[l0.diag[i]]);
      if (!d.isInvertible()) {
        ++singular;
        continue;
      }
      left_inverse_[i] = l0.a[l0.diag[i]] * unknown_scale_.asDiagonal();
      left_[i] = unknown_scale_.cwiseInverse().asDiagonal() * d.inverse();
    }
    if (singular) return false;
  }
  for (size_t l = 0; l + 1 < levels_.size(); ++l) levels_[l].galerkin(levels_[l + 1]);
  for (auto& l : levels_) {
    l.a_f.resize(l.a.size());
    float_loop(int(l.a.size()), l.a.size() > 4 * kParallelRows,
               [&](int q) { l.a_f[q] = l.a[q].cast<float>(); });
  }
  // The factorisations are independent: the coarsest level's dense LU and every partition of
  // every smoothed level are tasks shared among the threads (the coarse levels' are small and
  // the dense LU is serial: in one pool they run beside the finest level's partitions).
  const int smoothed = levels_.size() > 1 ? int(levels_.size()) - 1 : 1;
  std::vector<std::pair<int, int>> tasks;  // (level, partition); level -1: the dense LU
  if (levels_.size() > 1) tasks.emplace_back(-1, 0);
  for (int l = 0; l < smoothed; ++l)
    for (int p = 0; p + 1 < int(levels_[l].part_start.size()); ++p) tasks.emplace_back(l, p);
  int failed = 0;
  const int nt = int(tasks.size());
#pragma omp parallel for schedule(dynamic, 1) reduction(+ : failed)
  for (int t = 0; t < nt; ++t) {
    const auto [l, p] = tasks[t];
    if (l >= 0) {
      Level& f = levels_[l];
      failed += f.factorize_rows(f.part_start[p], f.part_start[p + 1]) ? 0 : 1;
      continue;
    }
    const Level& c = levels_.back();
    MatX dense = MatX::Zero(4 * c.n, 4 * c.n);
    for (int i = 0; i < c.n; ++i)
      for (int q = c.row_start[i]; q < c.row_start[i + 1]; ++q)
        dense.block<4, 4>(4 * i, 4 * c.col[q]) = c.a[q];
    coarsest_lu_.compute(dense);
    // PartialPivLU does not report singularity: check the pivots.
    const VecX piv = coarsest_lu_.matrixLU().diagonal().cwiseAbs();
    if (!(piv.minCoeff() > 1e-14 * piv.maxCoeff())) ++failed;
  }
  if (failed) return false;
  for (int l = 0; l < smoothed; ++l) levels_[l].store_factors_f();
  return true;
}

// y = A x over block-CSR rows, in the precision of the blocks (the single-precision product
// flushes denormals, see FlushDenormals).
// With b: y = b - A x.
template <class Blocks, class Vector>
void block_csr_multiply(int n, const std::vector<int>& row_start, const std::vector<int>& col,
                        const Blocks& blocks, const Vector& x, Vector& y,
                        const Vector* b = nullptr) {
  using Scalar = typename Vector::Scalar;
  y.resize(4 * n);
#pragma omp parallel if (n > kParallelRows)
  {
    std::optional<FlushDenormals> ftz;
    if (std::is_same_v<Scalar, float>) ftz.emplace();
#pragma omp for schedule(static)
    for (int i = 0; i < n; ++i) {
      Eigen::Matrix<Scalar, 4, 1> s = Eigen::Matrix<Scalar, 4, 1>::Zero();
      for (int q = row_start[i]; q < row_start[i + 1]; ++q)
        s += blocks[q] * x.template segment<4>(4 * col[q]);
      if (b)
        y.template segment<4>(4 * i) = b->template segment<4>(4 * i) - s;
      else
        y.template segment<4>(4 * i) = s;
    }
  }
}

void BlockIluGmres::Level::multiply(const VecX& x, VecX& y) const {
  block_csr_multiply(n, row_start, col, a, x, y);
}

void BlockIluGmres::Level::multiply(const Eigen::VectorXf& x, Eigen::VectorXf& y) const {
  block_csr_multiply(n, row_start, col, a_f, x, y);
}

void BlockIluGmres::Level::residual(const Eigen::VectorXf& b, const Eigen::VectorXf& x,
                                    Eigen::VectorXf& r) const {
  block_csr_multiply(n, row_start, col, a_f, x, r, &b);
}

void BlockIluGmres::Level::ilu_solve(const Eigen::VectorXf& b, Eigen::VectorXf& x) const {
  x.resize(4 * n);
  const int parts = int(part_start.size()) - 1;
#pragma omp parallel for schedule(static) if (parts > 1)
  for (int p = 0; p < parts; ++p) {
    const FlushDenormals ftz;
    if (no_fill) {  // lu_f's blocks: the lower factor's in lower_f, the upper A's
      for (int i = part_start[p]; i < part_start[p + 1]; ++i) {
        Eigen::Vector4f s = b.segment<4>(4 * i);
        const Eigen::Matrix4f* l = &lower_f[lower_start[i]];
        for (int q = lower_begin[i]; q < diag[i]; ++q) s -= *l++ * x.segment<4>(4 * col[q]);
        x.segment<4>(4 * i) = s;
      }
      backward_no_fill(p, x);
      continue;
    }
    for (int i = part_start[p]; i < part_start[p + 1]; ++i) {  // unit lower triangle
      Eigen::Vector4f s = b.segment<4>(4 * i);
      for (int q = lower_begin[i]; q < diag[i]; ++q) s -= lu_f[q] * x.segment<4>(4 * col[q]);
      x.segment<4>(4 * i) = s;
    }
    for (int i = part_start[p + 1] - 1; i >= part_start[p]; --i) {  // upper triangle
      Eigen::Vector4f s = x.segment<4>(4 * i);
      for (int q = diag[i] + 1; q < upper_end[i]; ++q) s -= lu_f[q] * x.segment<4>(4 * col[q]);
      x.segment<4>(4 * i) = diag_inverse_f[i] * s;
    }
  }
}

void BlockIluGmres::Level::backward_no_fill(int p, Eigen::VectorXf& v) const {
  for (int i = part_start[p + 1] - 1; i >= part_start[p]; --i) {
    Eigen::Vector4f s = v.segment<4>(4 * i);
    for (int q = diag[i] + 1; q < upper_end[i]; ++q) s -= a_f[q] * v.segment<4>(4 * col[q]);
    v.segment<4>(4 * i) = diag_inverse_f[i] * s;
  }
}

void BlockIluGmres::Level::presmooth_no_fill(const Eigen::VectorXf& b, Eigen::VectorXf& x,
                                             Eigen::VectorXf& r, Eigen::VectorXf& u) const {
  // The sweeps of ilu_solve (forward y = L^-1 b, backward x_i = D_i^-1 (y_i - u_i) with
  // u = A_U x), keeping u and y - u = D x: then b - A x = (D - A_D) x + L u - A_C x reads only
  // the lower factor, the diagonal and the dropped blocks.
  x.resize(4 * n);
  r.resize(4 * n);
  u.resize(4 * n);
  const auto sweeps = [&](int p) {
    for (int i = part_start[p]; i < part_start[p + 1]; ++i) {
      Eigen::Vector4f y = b.segment<4>(4 * i);
      const Eigen::Matrix4f* l = &lower_f[lower_start[i]];
      for (int q = lower_begin[i]; q < diag[i]; ++q) y -= *l++ * x.segment<4>(4 * col[q]);
      x.segment<4>(4 * i) = y;
    }
    for (int i = part_start[p + 1] - 1; i >= part_start[p]; --i) {
      Eigen::Vector4f ui = Eigen::Vector4f::Zero();
      for (int q = diag[i] + 1; q < upper_end[i]; ++q) ui += a_f[q] * x.segment<4>(4 * col[q]);
      const Eigen::Vector4f dx = x.segment<4>(4 * i) - ui;
      u.segment<4>(4 * i) = ui;
      r.segment<4>(4 * i) = dx;
      x.segment<4>(4 * i) = diag_inverse_f[i] * dx;
    }
  };
  const auto residual = [&](int i) {
    Eigen::Vector4f v = r.segment<4>(4 * i) - a_f[diag[i]] * x.segment<4>(4 * i);
    for (int q = row_start[i]; q < lower_begin[i]; ++q) v -= a_f[q] * x.segment<4>(4 * col[q]);
    const Eigen::Matrix4f* l = &lower_f[lower_start[i]];
    for (int q = lower_begin[i]; q < diag[i]; ++q) v += *l++ * u.segment<4>(4 * col[q]);
    for (int q = upper_end[i]; q < row_start[i + 1]; ++q) v -= a_f[q] * x.segment<4>(4 * col[q]);
    r.segment<4>(4 * i) = v;
  };
  partitions_then_rows(int(part_start.size()) - 1, n, sweeps, residual);
}

void BlockIluGmres::Level::postsmooth_no_fill(const Eigen::VectorXf& b, Eigen::VectorXf& x,
                                              Eigen::VectorXf& d) const {
  // The residual b - A x and the forward sweep on it in one pass over each row, then the
  // backward sweep; x is updated once every partition is done (the dropped blocks read it).
  d.resize(4 * n);
  const auto sweeps = [&](int p) {
    for (int i = part_start[p]; i < part_start[p + 1]; ++i) {
      Eigen::Vector4f y = b.segment<4>(4 * i);
      for (int q = row_start[i]; q < row_start[i + 1]; ++q) y -= a_f[q] * x.segment<4>(4 * col[q]);
      const Eigen::Matrix4f* l = &lower_f[lower_start[i]];
      for (int q = lower_begin[i]; q < diag[i]; ++q) y -= *l++ * d.segment<4>(4 * col[q]);
      d.segment<4>(4 * i) = y;
    }
    backward_no_fill(p, d);
  };
  partitions_then_rows(int(part_start.size()) - 1, n, sweeps,
                       [&](int i) { x.segment<4>(4 * i) += d.segment<4>(4 * i); });
}

void BlockIluGmres::vcycle(int l, const Eigen::VectorXf& b, Eigen::VectorXf& x) const {
  const Level& f = levels_[l];
  if (l + 1 == int(levels_.size())) {
    if (l == 0)
      f.ilu_solve(b, x);
    else
      x = coarsest_lu_.solve(b.cast<double>()).cast<float>();
    return;
  }
  Eigen::VectorXf& r = work_r_[l];
  if (pre_smoothing_ && f.no_fill) {
    f.presmooth_no_fill(b, x, r, work_d_[l]);
  } else if (pre_smoothing_) {
    f.ilu_solve(b, x);
    f.residual(b, x, r);
  } else {
    x.setZero(4 * f.n);
    r = b;
  }
  // Coarse correction: restrict (sum over each aggregate), solve, prolong (inject).
  Eigen::VectorXf& bc = work_b_[l + 1];
  Eigen::VectorXf& xc = work_x_[l + 1];
  f.restrict_to(r, bc);
  vcycle(l + 1, bc, xc);
  if (cycle_ > 1 && l + 2 < int(levels_.size())) {
    // W-cycle: once more on the coarse residual
    Eigen::VectorXf& rc = work_c_[l + 1];
    Eigen::VectorXf& ec = work_e_[l + 1];
    levels_[l + 1].residual(bc, xc, rc);
    vcycle(l + 1, rc, ec);
    xc += ec;
  }
  f.prolong_add(xc, x);
  // Post-smoothing on what the coarse levels left.
  if (f.no_fill) {
    f.postsmooth_no_fill(b, x, work_d_[l]);
    return;
  }
  f.residual(b, x, r);
  Eigen::VectorXf& d = work_d_[l];
  f.ilu_solve(r, d);
  x += d;
}

void BlockIluGmres::apply_preconditioner(const VecX& b, VecX& x) const {
  const FlushDenormals ftz;
  bf_ = b.cast<float>();
  vcycle(0, bf_, xf_);
  x = xf_.cast<double>();
}

int BlockIluGmres::solve(const VecX& b, VecX& x, const GmresOptions& opt, double& residual,
                         const Operator& op) const {
  // GMRES runs on L A M^-1 L^-1 (z = L M x) with right-hand side L b, L the residual scaling
  // (identity unless set_unknown_scales): the same iterates, residuals measured as ||L r||.
  auto scale_by = [&](const std::vector<Block>& m, VecX& v) {
    if (!scaled_) return;
    const int nb = levels_[0].n;
#pragma omp parallel for schedule(static) if (nb > kParallelVectorRows)
    for (int i = 0; i < nb; ++i) v.segment<4>(4 * i) = m[i] * v.segment<4>(4 * i);
  };
  auto apply = [&](const VecX& in, VecX& out) {
    if (op)
      op(in, out);
    else
      levels_[0].multiply(in, out);
    scale_by(left_, out);
  };
  // out = M^-1 L^-1 in, the scaling in the pass that converts to single precision.
  const int nb = levels_[0].n;
  auto precondition = [&](const VecX& in, VecX& out) {
    const FlushDenormals ftz;
    bf_.resize(4 * nb);
    if (scaled_)
      float_loop(nb, nb > kParallelVectorRows, [&](int i) {
        bf_.segment<4>(4 * i) = (left_inverse_[i] * in.segment<4>(4 * i)).cast<float>();
      });
    else
      float_loop(nb, nb > kParallelVectorRows,
                 [&](int i) { bf_.segment<4>(4 * i) = in.segment<4>(4 * i).cast<float>(); });
    vcycle(0, bf_, xf_);
    out.resize(4 * nb);
    float_loop(nb, nb > kParallelVectorRows,
               [&](int i) { out.segment<4>(4 * i) = xf_.segment<4>(4 * i).cast<double>(); });
  };
  const int n = 4 * levels_[0].n;
  x = VecX::Zero(n);
  VecX bs = b;
  scale_by(left_, bs);
  const double bnorm = std::sqrt(dot(bs, bs));
  residual = 0;
  if (bnorm == 0) return 0;
  const int m = std::max(1, opt.restart);
  std::vector<VecX> v(m + 1), z(m);
  MatX h = MatX::Zero(m + 1, m);
  VecX cs(m), sn(m), g(m + 1);
  VecX r = bs, w;
  int total = 0;
  double rnorm = bnorm;
  while (total < opt.max_iterations) {
    v[0] = r / rnorm;
    g.setZero();
    g(0) = rnorm;
    int k = 0;
    for (; k < m && total < opt.max_iterations; ++k, ++total) {
      precondition(v[k], z[k]);
      apply(z[k], w);
      for (int j = 0; j <= k; ++j) {  // modified Gram-Schmidt
        h(j, k) = dot(w, v[j]);
        axpy(-h(j, k), v[j], w);
      }
      h(k + 1, k) = std::sqrt(dot(w, w));
      // v_k+1 = w / h_k+1,k as (1 / h) w, the bits of axpy into zeros, in one pass.
      scale(h(k + 1, k) > 0 ? 1.0 / h(k + 1, k) : 0.0, w, v[k + 1]);
      for (int j = 0; j < k; ++j) {  // previous Givens rotations
        const double t = cs(j) * h(j, k) + sn(j) * h(j + 1, k);
        h(j + 1, k) = -sn(j) * h(j, k) + cs(j) * h(j + 1, k);
        h(j, k) = t;
      }
      const double d = std::hypot(h(k, k), h(k + 1, k));
      cs(k) = d > 0 ? h(k, k) / d : 1.0;
      sn(k) = d > 0 ? h(k + 1, k) / d : 0.0;
      h(k, k) = d;
      h(k + 1, k) = 0;
      g(k + 1) = -sn(k) * g(k);
      g(k) = cs(k) * g(k);
      if (std::abs(g(k + 1)) <= opt.relative_tolerance * bnorm || h(k, k) == 0) {
        ++k;
        ++total;
        break;
      }
    }
    // x += Z y with H y = g (upper triangular k x k).
    VecX y = h.topLeftCorner(k, k).triangularView<Eigen::Upper>().solve(g.head(k));
    for (int j = 0; j < k; ++j) axpy(y(j), z[j], x);
    apply(x, w);
    r = bs - w;
    rnorm = std::sqrt(dot(r, r));
    residual = rnorm / bnorm;
    if (residual <= opt.relative_tolerance || !std::isfinite(rnorm)) break;
  }
  return total;
}

}  // namespace dewing::fv
