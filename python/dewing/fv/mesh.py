"""Unstructured 2D meshes of triangles and quadrilaterals with named boundary groups, and
Gmsh files read through meshio."""

from __future__ import annotations

import numpy as np

from .. import _core
from .._validate import finite, float_array, index_array

__all__ = ["Mesh", "read_mesh"]


class Mesh:
    """An unstructured 2D mesh of triangles and quadrilaterals with named boundary groups.

    Parameters
    ----------
    nodes : array (n_nodes, 2)
        Coordinates (m).
    cells : sequence of sequences of int
        Node indices of each cell, 3 or 4 of them, counter-clockwise.
    boundaries : dict of str to array (n_edges, 2)
        For each boundary group, its edges as node pairs. Every boundary edge belongs to
        exactly one group. The order of the edges is the order of the group's faces in
        surface outputs.
    max_skewness : float
        Largest equiangle skewness accepted (0 = ideal, 1 = degenerate). Default 0.95.

    Raises ValueError naming the cell or edge on an inverted or degenerate cell, a cell above
    ``max_skewness``, an untagged boundary edge or NaN coordinates.
    """

    def __init__(self, nodes, cells, boundaries: dict, max_skewness: float = 0.95):
        nodes = float_array(nodes, "nodes", (None, 2))
        skew = finite(max_skewness, "max_skewness")
        if not 0.0 < skew <= 1.0:
            raise ValueError(f"max_skewness must lie in (0, 1], got {max_skewness!r}")
        if not isinstance(boundaries, dict) or not boundaries:
            raise ValueError("boundaries must be a non-empty dict of group name -> edges")
        names = list(boundaries)
        for name in names:
            if not isinstance(name, str):
                raise ValueError(f"boundary group names must be strings, got {name!r}")
        edges, group = [], []
        for g, name in enumerate(names):
            e = index_array(boundaries[name], f"boundaries[{name!r}]")
            if e.size % 2 or (e.ndim == 2 and e.shape[1] != 2) or e.ndim > 2:
                raise ValueError(f"boundaries[{name!r}] must be node pairs, shape (n, 2), got "
                                 f"shape {e.shape}")
            e = e.reshape(-1, 2)
            edges.extend(map(tuple, e.tolist()))
            group.extend([g] * len(e))
        cell_list = _check_cells(nodes, cells)
        self._core = _core.fv.Mesh(nodes, cell_list, edges, group, names, skew)
        self._names = names

    @classmethod
    def _from_core(cls, core):
        self = cls.__new__(cls)
        self._core = core
        self._names = list(core.group_names)
        return self

    @property
    def n_cells(self) -> int:
        return self._core.n_cells

    @property
    def n_nodes(self) -> int:
        return self._core.n_nodes

    @property
    def nodes(self) -> np.ndarray:
        """Node coordinates (n_nodes, 2) (m)."""
        return np.array(self._core.nodes)

    @property
    def cells(self) -> list:
        return self._core.cells

    @property
    def groups(self) -> list:
        """Names of the boundary groups."""
        return list(self._names)

    @property
    def centroids(self) -> np.ndarray:
        return np.array(self._core.centroids)

    @property
    def volumes(self) -> np.ndarray:
        """Cell areas (m^2)."""
        return np.array(self._core.volumes)

    @property
    def skewness(self) -> np.ndarray:
        return np.array(self._core.skewness)

    def group_index(self, name: str) -> int:
        if name not in self._names:
            raise ValueError(f"unknown boundary name {name!r}; the mesh has {self._names}")
        return self._names.index(name)

    def face_geometry(self, name: str) -> dict:
        """Face centres (n, 2), unit normals out of the fluid (n, 2) and lengths (n,) of a group."""
        g = np.array(self._core.face_geometry(self._core.group_faces(self.group_index(name))))
        return {"centre": g[:, 0:2], "normal": g[:, 2:4], "length": g[:, 4]}

    def __repr__(self):
        return f"Mesh({self.n_cells} cells, {self.n_nodes} nodes, groups {self._names})"


def _check_cells(nodes, cells):
    """The cells as lists of ints, after the checks the C++ core does not make: integer
    indices (never truncated), 3 or 4 distinct nodes in range, no duplicated cell, no two cells
    over each other, convex quadrilaterals. Raises ValueError naming the cell."""
    if isinstance(cells, (str, bytes)) or not hasattr(cells, "__len__") or not len(cells):
        raise ValueError(f"cells must be a non-empty sequence of node-index sequences, got "
                         f"{cells!r:.60}")
    n = len(nodes)
    try:
        sizes = np.array([len(c) for c in cells])
    except TypeError:
        raise ValueError("cells must be a sequence of node-index sequences") from None
    bad = np.flatnonzero((sizes != 3) & (sizes != 4))
    if bad.size:
        raise ValueError(f"cells[{bad[0]}] must list 3 or 4 node indices, got {sizes[bad[0]]}")
    # Padded (n_cells, 4) table, -1 past a triangle's third node; checked row-wise as a whole.
    table = -np.ones((len(cells), 4), dtype=np.int64)
    for k in (3, 4):
        rows = np.flatnonzero(sizes == k)
        if rows.size:
            try:
                block = index_array([cells[i] for i in rows], "cells")
            except ValueError:
                for i in rows:  # name the offending cell
                    index_array(cells[i], f"cells[{i}]")
                raise
            if block.shape != (rows.size, k):
                raise ValueError(f"cells must be sequences of integer node indices, got a "
                                 f"block of shape {block.shape}")
            table[rows, :k] = block
    real = table >= 0
    out_of_range = (table >= n) | ((table < 0) & (np.arange(4) < sizes[:, None]))
    if np.any(out_of_range):
        c, k = np.argwhere(out_of_range)[0]
        raise ValueError(f"cells[{c}] refers to node {table[c, k]}, out of range [0, {n - 1}]")
    st = np.sort(table, axis=1)
    repeated = np.any((st[:, 1:] == st[:, :-1]) & (st[:, 1:] >= 0), axis=1)
    if np.any(repeated):
        c = int(np.flatnonzero(repeated)[0])
        raise ValueError(f"cells[{c}] repeats a node: {table[c][real[c]].tolist()}")
    _, first, inverse, counts = np.unique(st, axis=0, return_index=True, return_inverse=True,
                                          return_counts=True)
    dup = np.flatnonzero(counts[inverse.ravel()] > 1)
    if dup.size:
        c = int(dup[dup != first[inverse.ravel()[dup]]][0])
        raise ValueError(f"cells[{c}] duplicates cells[{first[inverse.ravel()[c]]}] (nodes "
                         f"{table[c][real[c]].tolist()})")
    # Directed edges k -> k + 1 of every cell: an edge met twice in the same direction belongs
    # to two cells on the same side of it, which lie over each other.
    nxt = np.where(np.arange(4) < sizes[:, None] - 1, np.roll(table, -1, axis=1), table[:, :1])
    tail, head = table[real], nxt[real]
    owner = np.repeat(np.arange(len(cells)), sizes)
    pt, ph = nodes[tail], nodes[head]
    area = 0.5 * np.bincount(owner, pt[:, 0] * ph[:, 1] - ph[:, 0] * pt[:, 1], len(cells))
    if not np.all(area > 0):
        # Inverted or degenerate cells: the core's test names them.
        return [row[:k].tolist() for row, k in zip(table, sizes)]
    code = tail * n + head
    order = np.argsort(code, kind="stable")
    again = np.flatnonzero(np.diff(code[order]) == 0)
    if again.size:
        i, j = order[again[0]], order[again[0] + 1]
        raise ValueError(f"cells[{owner[j]}] and cells[{owner[i]}] lie over each other (both have "
                         f"the edge {tail[i]} -> {head[i]}: one is folded over the other)")
    boundary = ~np.isin(head * n + tail, code)
    out = [row[:k].tolist() for row, k in zip(table, sizes)]
    check_convex(nodes, out, "cells")
    _check_winding(nodes, table, sizes, np.column_stack([tail[boundary], head[boundary]]),
                   owner[boundary])
    return out


def check_convex(nodes, cells, name="cells"):
    """ValueError naming the first quadrilateral of ``cells`` (a list of node lists, or the
    pair (quads (n, 4), their cell indices) of :func:`quadrilaterals`) with a reflex or
    straight corner, which the skewness test of the core cannot see. Inverted cells are left to
    the core's test, which names them."""
    quads, index = quadrilaterals(cells) if isinstance(cells, list) else cells
    if not len(quads):
        return
    p = nodes[quads]                                    # (n, 4, 2)
    d = np.roll(p, -1, axis=1) - p                      # edge k: corner k -> k + 1
    e = np.roll(d, -1, axis=1)
    turn = d[:, :, 0] * e[:, :, 1] - d[:, :, 1] * e[:, :, 0]
    area = 0.5 * np.sum(p[:, :, 0] * np.roll(p[:, :, 1], -1, axis=1)
                        - np.roll(p[:, :, 0], -1, axis=1) * p[:, :, 1], axis=1)
    bad = np.flatnonzero((area > 0) & np.any(turn <= 0, axis=1))
    if bad.size:
        q = bad[0]
        at = quads[q][(int(np.argmin(turn[q])) + 1) % 4]
        raise ValueError(f"{name}[{index[q]}] is a non-convex quadrilateral (a reflex or "
                         f"straight angle at node {at}, ({nodes[at, 0]:g}, {nodes[at, 1]:g})); "
                         f"split it into triangles")


def quadrilaterals(cells):
    """The quadrilaterals of a list of cells, (n, 4) node indices, and their cell indices."""
    index = np.array([i for i, c in enumerate(cells) if len(c) == 4], dtype=np.int64)
    return np.array([cells[i] for i in index], dtype=np.int64).reshape(-1, 4), index


def _check_winding(nodes, table, sizes, boundary, owner):
    """ValueError if cells lie over each other where no shared edge shows it: two boundary
    edges that cross, or a cell next to the boundary about whose centre the boundary (its edges
    oriented with the cells on their left) winds other than once. With consistently oriented
    cells the number of layers is that winding number, constant between boundary curves that do
    not cross, and every such region has a cell next to the boundary: the test is complete, at
    O(n_boundary_edges^2) cost."""
    if not len(boundary):
        return
    a_pt, b_pt = nodes[boundary[:, 0]], nodes[boundary[:, 1]]

    def side(p, q, x):  # sign of (q - p) x (x - p), broadcast
        return np.sign((q[..., 0] - p[..., 0]) * (x[..., 1] - p[..., 1])
                       - (q[..., 1] - p[..., 1]) * (x[..., 0] - p[..., 0]))

    block = max(1, 2_000_000 // len(boundary))
    for start in range(0, len(boundary), block):
        sl = slice(start, start + block)
        p, q = a_pt[sl, None], b_pt[sl, None]
        cross = ((side(p, q, a_pt[None]) * side(p, q, b_pt[None]) < 0)
                 & (side(a_pt[None], b_pt[None], p) * side(a_pt[None], b_pt[None], q) < 0))
        if np.any(cross):
            i, j = np.argwhere(cross)[0]
            e, f = boundary[start + i], boundary[j]
            raise ValueError(f"the boundary edges {e[0]}-{e[1]} and {f[0]}-{f[1]} cross: cells "
                             f"overlap (cells[{owner[start + i]}] and cells[{owner[j]}])")
    cells = np.unique(owner)
    pts = nodes[np.maximum(table[cells], 0)] * (table[cells] >= 0)[..., None]
    centres = pts.sum(axis=1) / sizes[cells, None]
    for start in range(0, len(centres), block):
        x = centres[start:start + block, None, :]
        u, v = a_pt[None] - x, b_pt[None] - x
        angle = np.arctan2(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0],
                           np.einsum("ijk,ijk->ij", u, v))
        winding = np.rint(angle.sum(axis=1) / (2.0 * np.pi)).astype(int)
        bad = np.flatnonzero(winding != 1)
        if bad.size:
            c = cells[start + int(bad[0])]
            x0 = centres[start + int(bad[0])]
            raise ValueError(f"cells[{c}] (centre ({x0[0]:g}, {x0[1]:g})) is covered "
                             f"{winding[bad[0]]} times by the mesh: cells overlap")


def _bandwidth_order(cells):
    """Cells in reverse Cuthill-McKee order of their face adjacency: a narrow matrix band
    makes the ILU(0) preconditioner of the implicit solver far more effective."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    owner = {}
    rows, cols = [], []
    for c, cell in enumerate(cells):
        for k in range(len(cell)):
            e = tuple(sorted((cell[k], cell[(k + 1) % len(cell)])))
            if e in owner:
                rows += [owner[e], c]
                cols += [c, owner[e]]
            else:
                owner[e] = c
    n = len(cells)
    adj = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    perm = reverse_cuthill_mckee(adj, symmetric_mode=True)
    return [cells[i] for i in perm]


def read_mesh(path, max_skewness: float = 0.95) -> Mesh:
    """Read a 2D Gmsh mesh (through meshio); its physical names become the boundary groups.

    Triangles and quadrilaterals are the cells (renumbered in reverse Cuthill-McKee order, which
    the implicit solver's preconditioner needs); line elements tagged with a named physical
    group are the boundary edges. Cells are reoriented counter-clockwise if the whole mesh is
    clockwise; a mesh with cells of both orientations has inverted cells and raises ValueError.

    Every unreadable or unusable file (missing, not a mesh, a format the reader cannot parse,
    boundary lines without named physical groups, a mesh that fails the checks of
    :class:`Mesh`) raises one ValueError that names the file and says what is wrong; the reader
    library's own exceptions (and its ``sys.exit``) never escape.
    """
    import os

    skew = finite(max_skewness, "max_skewness")
    if not 0.0 < skew <= 1.0:
        raise ValueError(f"max_skewness must lie in (0, 1], got {max_skewness!r}")
    try:
        import meshio
    except ImportError as e:  # pragma: no cover
        raise ImportError("dewing.fv.read_mesh needs meshio (pip install meshio)") from e
    try:
        name = os.fspath(path)
    except TypeError:
        raise ValueError(f"path must be a file name, got {path!r}") from None
    if not os.path.isfile(name):
        raise ValueError(f"mesh file {name!r}: no such file")
    try:
        m = meshio.read(name)
    except (SystemExit, Exception) as e:
        # meshio raises its internals (UnicodeDecodeError, IndexError, ...) or exits the
        # interpreter on some malformed files: one ValueError instead.
        what = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
        raise ValueError(f"mesh file {name!r}: cannot be read as a mesh ({what})") from None
    try:
        return _mesh_of(m, skew)
    except ValueError as e:
        raise ValueError(f"mesh file {name!r}: {e}") from None
    except Exception as e:
        raise ValueError(f"mesh file {name!r}: unusable mesh ({type(e).__name__}: {e})") from None


def _mesh_of(m, max_skewness):
    """The Mesh of a meshio mesh read from a Gmsh file (see :func:`read_mesh`)."""
    pts = np.asarray(m.points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] < 2 or not len(pts):
        raise ValueError("no node coordinates")
    if pts.shape[1] > 2 and np.any(pts[:, 2:] != 0.0):
        raise ValueError("the nodes are not in the plane z = 0 (a 2D mesh is needed)")
    pts = pts[:, :2]
    names = {}
    for name, data in m.field_data.items():
        if len(data) >= 2 and int(data[1]) == 1:
            names[int(data[0])] = name
    phys = m.cell_data.get("gmsh:physical")
    cells, boundaries = [], {}
    for k, block in enumerate(m.cells):
        if block.type in ("triangle", "quad"):
            cells.extend(block.data.tolist())
        elif block.type == "line":
            if phys is None or not names:
                raise ValueError("the boundary lines carry no named physical groups (tag each "
                                 "boundary with a Physical Curve and a name in Gmsh)")
            for e, tag in zip(block.data, phys[k]):
                if int(tag) not in names:
                    raise ValueError(f"boundary lines of physical tag {int(tag)} have no "
                                     f"physical name (name every Physical Curve in Gmsh)")
                boundaries.setdefault(names[int(tag)], []).append(tuple(int(v) for v in e))
    if not cells:
        raise ValueError("no triangles or quadrilaterals")
    if not boundaries:
        raise ValueError("no boundary lines (tag the boundaries with named Physical Curves)")
    area = []
    for c in cells:
        p = pts[c]
        area.append(0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
    area = np.array(area)
    if np.all(area < 0):
        cells = [c[::-1] for c in cells]
    cells = _bandwidth_order(cells)
    used = np.unique(np.concatenate([np.ravel(c) for c in cells]))
    # Drop nodes not used by a cell (Gmsh keeps geometry points).
    remap = -np.ones(len(pts), dtype=np.int64)
    remap[used] = np.arange(len(used))
    cells = [remap[np.asarray(c)].tolist() for c in cells]
    boundaries = {n: remap[np.asarray(e)] for n, e in boundaries.items()}
    for n, e in boundaries.items():
        if np.any(e < 0):
            raise ValueError(f"the boundary {n!r} has edges on nodes of no cell")
    return Mesh(pts[used], cells, boundaries, max_skewness=max_skewness)
