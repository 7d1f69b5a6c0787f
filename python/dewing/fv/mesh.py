"""Unstructured 2D meshes of triangles and quadrilaterals with named boundary groups, and
Gmsh files read through meshio."""

from __future__ import annotations

import numpy as np

from .. import _core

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
        nodes = np.ascontiguousarray(nodes, dtype=float)
        if nodes.ndim != 2 or nodes.shape[1] != 2:
            raise ValueError(f"nodes must have shape (n_nodes, 2), got {nodes.shape}")
        if not np.all(np.isfinite(nodes)):
            raise ValueError("nodes contain NaN or inf")
        if not isinstance(boundaries, dict) or not boundaries:
            raise ValueError("boundaries must be a non-empty dict of group name -> edges")
        names = list(boundaries)
        edges, group = [], []
        for g, name in enumerate(names):
            e = np.asarray(boundaries[name], dtype=np.int64).reshape(-1, 2)
            edges.extend(map(tuple, e.tolist()))
            group.extend([g] * len(e))
        cell_list = [list(map(int, c)) for c in cells]
        self._core = _core.fv.Mesh(nodes, cell_list, edges, group, names, float(max_skewness))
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
    the implicit solver's preconditioner needs); line elements tagged with a physical name are
    the boundary edges. Cells are reoriented counter-clockwise if the whole mesh is clockwise;
    a mesh with cells of both orientations has inverted cells and raises ValueError.
    """
    try:
        import meshio
    except ImportError as e:  # pragma: no cover
        raise ImportError("dewing.fv.read_mesh needs meshio (pip install meshio)") from e
    m = meshio.read(path)
    pts = np.asarray(m.points, dtype=float)[:, :2]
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
            if phys is None:
                raise ValueError(f"{path}: line elements carry no physical tags")
            for e, tag in zip(block.data, phys[k]):
                name = names.get(int(tag), f"group_{int(tag)}")
                boundaries.setdefault(name, []).append(tuple(int(v) for v in e))
    if not cells:
        raise ValueError(f"{path}: no triangles or quadrilaterals")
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
    return Mesh(pts[used], cells, boundaries, max_skewness=max_skewness)


