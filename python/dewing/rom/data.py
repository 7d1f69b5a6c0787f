"""Full-order histories as the ROMs' arrays.

The ROM package does not import the coupled code: :func:`history_arrays` takes any object with
the attributes of :class:`dewing.fsi.CoupledHistory` (``time``, ``deflection``, ``velocity``,
``acceleration``, ``voltage``, ``cl``, ``x``, ``station_force``), and
:func:`string_from_structure` any structural model with a ``prestressed`` state and a
``membrane`` (:class:`dewing.StructuralModel`).
"""

from __future__ import annotations

import numpy as np

from .string_model import StringModel

__all__ = ["history_arrays", "string_from_structure", "nodal_electrode"]


def nodal_electrode(coverage):
    """Nodal electrode indicators theta_j from an element coverage (one value per element, e.g.
    ``Membrane.electrode_coverage``): the mean of the elements that meet at each node, so that
    the string's element coverage (theta_i + theta_i+1) / 2 keeps the covered length."""
    cov = np.asarray(coverage, dtype=float)
    if cov.ndim != 1 or cov.size < 2 or not np.all(np.isfinite(cov)):
        raise ValueError("coverage must be a 1-D array of at least 2 finite element values")
    th = np.empty(cov.size + 1)
    th[0], th[-1] = cov[0], cov[-1]
    th[1:-1] = 0.5 * (cov[:-1] + cov[1:])
    return th


def string_from_structure(structure, *, electrode=None, reference_deflection=None) -> StringModel:
    """The string model of Eqs. 6 and 8 at a structural model's stations, from its prestressed
    state (chordwise tension and thickness per element), its material's density and
    permittivity, and its electrode (default: the membrane's, as nodal indicators by
    :func:`nodal_electrode`; or give one value per station). ``reference_deflection``: y of
    Eq. 8 (m, one value per station; e.g. a history's first sample, the equilibrium at 0 V)."""
    s0 = structure.prestressed
    membrane = structure.membrane
    mat = membrane.material
    theta = nodal_electrode(membrane.electrode_coverage) if electrode is None else electrode
    return StringModel(np.asarray(s0.x), s0.tension_element, s0.thickness_element, mat.density,
                       mat.permittivity, electrode=theta, reference_deflection=reference_deflection)


def history_arrays(history, string: StringModel | None = None) -> dict:
    """The arrays of :meth:`StructureBasedROM.identify` and :meth:`AeroelasticROM.identify`
    from a coupled history: "displacement", "velocity", "acceleration" (shape (m, N), one
    snapshot per column), "v2" (V^2), "cl", "time" (s), "dt" (the sampling interval, s) and,
    when ``string`` is given and the history has ``station_force``, "pressure_jump" (Pa): the
    nodal pressure jump dp whose consistent load F dp (``string.pressure_load()``) is the
    recorded vertical force at each station (viscous tractions included); else the history's
    own ``pressure_jump`` (the face pressures interpolated to the stations), if it has one."""
    t = np.asarray(history.time, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError("history: its time must be a 1-D array of at least two samples")
    dt = np.diff(t)
    # The recorder also samples the end of a run: drop a last sample that breaks the spacing.
    keep = t.size
    if dt.size > 1 and abs(dt[-1] - dt[0]) > 1e-6 * dt[0]:
        keep -= 1
    dt = np.diff(t[:keep])
    if np.max(np.abs(dt - dt[0])) > 1e-6 * dt[0]:
        raise ValueError("history: its samples are not uniformly spaced")
    out = {"time": t[:keep], "dt": float(dt[0])}
    for key, name in (("displacement", "deflection"), ("velocity", "velocity"),
                      ("acceleration", "acceleration")):
        out[key] = np.asarray(getattr(history, name), dtype=float)[:keep].T
    out["v2"] = np.asarray(history.voltage, dtype=float)[:keep] ** 2
    out["cl"] = np.asarray(history.cl, dtype=float)[:keep]
    force = getattr(history, "station_force", None)
    jump = getattr(history, "pressure_jump", None)
    if string is not None and force is not None:
        f = np.asarray(force, dtype=float)[:keep].T
        if f.shape[0] != string.n_stations:
            raise ValueError(f"string: {string.n_stations} stations, the history has {f.shape[0]}")
        out["pressure_jump"] = np.linalg.solve(string.pressure_load(), f)
    elif jump is not None:
        # Without station_force: the recorded station pressures (interpolated face pressures).
        out["pressure_jump"] = np.asarray(jump, dtype=float)[:keep].T
    return out
