#pragma once
/// \file linear_solver.h
/// Restarted GMRES, right-preconditioned by an aggregation multigrid V-cycle with block ILU(0)
/// smoothing (4x4 blocks): the linear solver of the pseudo-time iterations. The matrix comes
/// as an Eigen sparse matrix with a 4x4 block pattern (FlowModel::jacobian_pattern()); its
/// blocks are copied into a block-CSR array whose layout is fixed at construction, and so are
/// the coarse levels (Galerkin products of piecewise-constant aggregation).
#include <functional>
#include <vector>

#include <Eigen/Dense>

#include "dewing/common/types.h"

namespace dewing::fv {

/// Multigrid hierarchy of the preconditioner. Level 0 is the matrix; each coarser level groups
/// the block rows of the one above into aggregates (greedy: a row with all its neighbours, the
/// stragglers joining a neighbouring aggregate, about 5 rows each on quadrilateral meshes) and
/// carries the Galerkin matrix P^T A P of the piecewise-constant prolongation P. A V-cycle
/// smooths with block ILU(0) on every level and solves the coarsest exactly. The coarse levels
/// remove the smooth, globally coupled error (the acoustic pressure modes of a low-Mach time
/// step) that ILU(0) alone damps slowly. `levels` = 1 is plain ILU(0).
struct MultigridOptions {
  int levels = 8;             ///< most levels, the matrix included (1: ILU(0) only)
  int coarsest_rows = 48;     ///< stop coarsening at this many block rows (solved by dense LU)
  bool pre_smoothing = true;  ///< ILU(0) before the coarse correction too (post: always)
  /// The finest level's ILU(0) (and that of any coarse level of >= 2000 rows) drops the
  /// couplings between this many contiguous blocks of rows, which are then factorised and
  /// solved in parallel (OpenMP); the coarser levels carry
  /// what is dropped. A fixed number, not the thread count, so that results do not depend on
  /// the number of threads. Only with coarse levels (levels > 1), which carry what is dropped
  /// (steady membrane solve, plain ILU(0): 1430 Krylov iterations whole, 1825 in two halves).
  int smoother_partitions = 2;
  /// With a strength threshold (strength > 0), each cut between partitions is placed where the
  /// coupling it drops (the sum of the strength measure below over the blocks across it) is
  /// smallest, within +-partition_window of a partition's rows of the even cut; 0: even cuts.
  /// From the matrix values, not the thread count: results stay thread-independent.
  double partition_window = 0.2;
  /// Coarse corrections per level: 1 is a V-cycle, 2 a W-cycle (each coarse level is visited
  /// twice from the one above, the second time on what the first left). With aggregation's
  /// piecewise-constant prolongation a V-cycle weakens as levels are added (the Krylov count
  /// grows with the mesh); a W-cycle keeps it nearly mesh-independent at ~1.5x the work of
  /// the coarse levels.
  int cycle = 1;
  /// Strength of connection for the aggregation: block row i aggregates with a neighbour j
  /// only if s_ij >= strength * max_k s_ik, s_ij = max over the four unknowns of
  /// |A_ij(k,k) / A_ii(k,k)|, from the values of the matrix the hierarchy is built with (the
  /// first one factorised). 0 aggregates every neighbour. On stretched boundary-layer cells
  /// the strong couplings are across the layer: the aggregates follow them (semi-coarsening).
  double strength = 0.0;
  /// The strength threshold of the coarse levels' aggregation (of the Galerkin matrices);
  /// negative: `strength`. The finest level's aggregates follow the mesh's anisotropy (the
  /// boundary layer's stretched cells) and need the stricter threshold; below it a looser one
  /// coarsens faster at little cost in iterations (membrane O-grid, 87k cells, dt* 0.1, Krylov
  /// iterations a step with the finest / coarse thresholds 0.5 / 0.5: 20.3, 0.5 / 0.25: 21.3,
  /// 0.25 / 0.5: 34.0, 0.25 / 0.25: 34.7; benchmarks/README.md, branch krylov11).
  double coarse_strength = -1.0;
  /// On a level whose ILU(0) has no fill (a matrix graph without triangles inside each
  /// partition, as the first-neighbour Jacobian of a quadrilateral grid), the factor's
  /// off-diagonal blocks are A's (L = A_L D^-1, U = A_U): only L and the pivots are stored, and
  /// the cycle shares passes over A between the residuals and the sweeps (the
  /// post-smoothing's residual and forward sweep in one pass; the pre-smoothing's residual
  /// from the sweeps' by-products, b - A x = (D - A_D) x + L A_U x - A_C x, A_C the
  /// couplings the partitions drop). The ILU(0) solve is bitwise the general one's; the
  /// residuals differ from b - A x by single-precision rounding.
  /// false: the general ILU(0) on every level (for tests and measurements).
  bool fused_smoothing = true;
};

struct GmresOptions {
  /// ||b - A x|| <= tol ||b|| (inexact Newton). 0.01 is robust for steady solves (0.1
  /// stagnates on the 48k-cell membrane mesh); physical steps converge with 0.1.
  double relative_tolerance = 0.01;
  int restart = 40;          ///< Krylov vectors per cycle
  int max_iterations = 200;  ///< total GMRES iterations
};

class BlockIluGmres {
public:
  /// \param pattern  sparse matrix whose nonzeros are full 4x4 blocks, including the diagonal
  /// \param same_pattern  a solver built for the same pattern, whose block structure is taken
  ///   instead of being found again (the hierarchy below is built anew from `pattern`'s values)
  explicit BlockIluGmres(const SpMat& pattern, const MultigridOptions& mg = MultigridOptions{},
                         const BlockIluGmres* same_pattern = nullptr);
  /// Copy the values of `a` (same pattern as at construction), build the coarse matrices and
  /// factorise every level. Returns false if a diagonal block (or the coarsest matrix) is
  /// singular.
  bool factorize(const SpMat& a);
  /// y = A x for a matrix-free operator (GMRES then solves with it, preconditioned by the
  /// factorised matrix).
  using Operator = std::function<void(const VecX& x, VecX& y)>;
  /// Solve A x = b approximately; x starts at zero. Returns the iterations used; `residual`
  /// gets the final relative residual norm. `op`, when given, replaces the stored matrix.
  int solve(const VecX& b, VecX& x, const GmresOptions& opt, double& residual,
            const Operator& op = nullptr) const;
  /// Measure residuals, from the next factorize() on, in the norm || S^-1 D^-1 r || with D the
  /// diagonal blocks of A and S = diag(scale) per block: the block-Jacobi correction a residual
  /// would cause, in the units of each unknown. Without it the 2-norm of an unscaled system is
  /// dominated by its largest equation (at low Mach the energy equation, by a factor c_p T/V^2,
  /// so that a relative tolerance would converge little else).
  void set_unknown_scales(const Eigen::Vector4d& scale) {
    unknown_scale_ = scale;
    scale_next_ = true;
  }
  void clear_unknown_scales() { scale_next_ = false; }
  /// Block rows of each level, finest first.
  std::vector<int> level_sizes() const;
  /// The first row of each smoother partition of a level, and its number of rows last.
  std::vector<int> partition_starts(int level) const;

  /// x = M^-1 b: one V-cycle (the preconditioner GMRES uses).
  void apply_preconditioner(const VecX& b, VecX& x) const;

private:
  using Block = Eigen::Matrix4d;
  struct Level {
    int n = 0;                        // block rows
    std::vector<int> row_start, col;  // block CSR
    std::vector<int> diag;            // index of the diagonal block in each row
    std::vector<Block> a, lu, diag_inverse;
    // Single-precision copies the V-cycle works with: a preconditioner needs no more, and
    // the triangular solves and products are memory-bound.
    std::vector<Eigen::Matrix4f> a_f, lu_f, diag_inverse_f;
    // ILU(0) restricted to row partitions: partition boundaries, and per row the first lower
    // and one past the last upper block inside the row's partition.
    std::vector<int> part_start, lower_begin, upper_end;
    // ILU(0) without fill (MultigridOptions::fused_smoothing): U's off-diagonal blocks are
    // A's, so only the lower factor L_ik = A_ik D_k^-1 is stored, compactly (lower_f, row i's
    // from lower_start[i]); lu and lu_f are not. transpose_block[q]: the block (col[q], i).
    bool no_fill = false;
    std::vector<int> transpose_block, lower_start;
    std::vector<Eigen::Matrix4f> lower_f;
    // Restriction to the next level: aggregate of each row, coarse block of each block, and
    // the same by the coarse level (CSR, ascending): the fine rows of each aggregate and the
    // fine blocks of each coarse block, so that the sums run in parallel over the coarse rows
    // or blocks, each in the order of the serial scatter (bitwise its result).
    std::vector<int> aggregate, coarse_block;
    std::vector<int> member_start, members, source_start, sources;
    void multiply(const VecX& x, VecX& y) const;  // y = A x
    void multiply(const Eigen::VectorXf& x, Eigen::VectorXf& y) const;
    void residual(const Eigen::VectorXf& b, const Eigen::VectorXf& x,
                  Eigen::VectorXf& r) const;  // r = b - A x
    /// bc = R r (the sum over each aggregate) and x += P xc (injection).
    void restrict_to(const Eigen::VectorXf& r, Eigen::VectorXf& bc) const;
    void prolong_add(const Eigen::VectorXf& xc, Eigen::VectorXf& x) const;
    /// c.a = P^T a P from this level's blocks.
    void galerkin(Level& c) const;
    void ilu_solve(const Eigen::VectorXf& b, Eigen::VectorXf& x) const;  // x = (LU)^-1 b
    /// The single-precision copies of the factors (after factorize_rows on every partition).
    void store_factors_f();
    /// Contiguous row partitions, each cut where the couplings it drops are weakest within
    /// +-window of a partition's rows of the even cut (window 0: the even cuts).
    void set_partitions(int parts, double window);
    bool factorize_rows(int begin, int end);
    /// Sets no_fill (and transpose_block) if no row's ILU(0) elimination meets a fill
    /// position inside its partition.
    void detect_no_fill();
    // The no-fill level's smoothing steps (see MultigridOptions::fused_smoothing).
    /// x = M^-1 b and r = b - A x; u is scratch.
    void presmooth_no_fill(const Eigen::VectorXf& b, Eigen::VectorXf& x, Eigen::VectorXf& r,
                           Eigen::VectorXf& u) const;
    /// x += M^-1 (b - A x); d is scratch.
    void postsmooth_no_fill(const Eigen::VectorXf& b, Eigen::VectorXf& x, Eigen::VectorXf& d) const;
    // The no-fill backward sweep of partition p in place: v_i = D_i^-1 (v_i - sum A_U,iq v_q).
    void backward_no_fill(int p, Eigen::VectorXf& v) const;
  };
  static Level coarsen(Level& fine, double strength);
  void copy_values(const SpMat& a, Level& l0) const;  // l0.a from a's values (value_map_)
  void vcycle(int l, const Eigen::VectorXf& b, Eigen::VectorXf& x) const;

  std::vector<Level> levels_;
  std::vector<int> value_map_;  // SpMat value k -> 16 * block + 4 * col_local + row_local
  bool pre_smoothing_ = false;
  int cycle_ = 1;
  Eigen::PartialPivLU<MatX> coarsest_lu_;  // the coarsest level (when there are two or more)
  // Per-level V-cycle scratch: right-hand side, solution, residual, post-smoothing update,
  // and the W-cycle's second coarse residual and correction.
  mutable std::vector<Eigen::VectorXf> work_b_, work_x_, work_r_, work_d_, work_c_, work_e_;
  mutable Eigen::VectorXf bf_, xf_;
  // Residual-norm scaling (see set_unknown_scales): L = S^-1 D^-1 per block and its inverse.
  bool scale_next_ = false;  // requested for the next factorize()
  bool scaled_ = false;      // in force (left_ is built)
  Eigen::Vector4d unknown_scale_ = Eigen::Vector4d::Ones();
  std::vector<Block> left_, left_inverse_;
};

}  // namespace dewing::fv
