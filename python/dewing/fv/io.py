"""Flow fields to files: VTK through meshio, written atomically."""

from __future__ import annotations

import numpy as np

from ..io import _atomic

__all__ = ["write_vtk"]

_VTK_FORMATS = {".vtk": "vtk", ".vtu": "vtu"}


def write_vtk(solver, path):
    """Write the mesh and the cell fields of a :class:`FlowSolver` to ``path``: legacy VTK
    (``.vtk``, binary) or VTK XML (``.vtu``), by the suffix, for ParaView. Written to a temporary
    file and renamed: a failed write leaves any earlier file in place.

    Cell fields: ``pressure_gauge`` p - p_inf (Pa), ``temperature`` (K), ``density`` (kg/m^3),
    ``mach`` (-), ``velocity`` (m/s, with a zero z component). Cells are written triangles first,
    then quadrilaterals, each in the mesh's order (``cell_index`` holds each one's index in the
    mesh).
    """
    import meshio
    from pathlib import Path

    path = Path(path)
    fmt = _VTK_FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise ValueError(f"path must end in .vtk or .vtu, got {str(path)!r}")
    w = solver.state
    rho, mach = (np.asarray(a) for a in solver._model.derived_fields(w))
    nodes = solver.mesh.nodes
    cells = solver.mesh.cells
    sizes = np.array([len(c) for c in cells])
    blocks, order = [], []
    for kind, n in (("triangle", 3), ("quad", 4)):
        idx = np.flatnonzero(sizes == n)
        if idx.size:
            blocks.append((kind, np.array([cells[i] for i in idx], dtype=np.int64)))
            order.append(idx)
    fields = {"pressure_gauge": w[:, 0], "temperature": w[:, 3], "density": rho, "mach": mach,
              "velocity": np.column_stack([w[:, 1:3], np.zeros(len(w))]),
              "cell_index": np.arange(len(w), dtype=float)}
    cell_data = {k: [v[i] for i in order] for k, v in fields.items()}
    points = np.column_stack([nodes, np.zeros(len(nodes))])
    mesh = meshio.Mesh(points, blocks, cell_data=cell_data)
    return _atomic(path, lambda tmp: meshio.write(tmp, mesh, file_format=fmt))
