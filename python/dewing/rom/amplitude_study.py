"""The amplitude study of the paper's section IV.A: one structure-based ROM per training
amplitude V0 (the same sweep at 150, 250 and 500 V in the paper), with their POD mode counts
and cumulative energies (Fig. 2b), Cl transfer functions from Phi = V^2 (Fig. 3) and the table
of St and damping ratio per mode (Table 1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .pod import DEFAULT_ENERGY, pod
from .statespace import ModalTable
from .structure_based import StructureBasedROM

__all__ = ["AmplitudeStudy", "amplitude_study"]


@dataclass
class AmplitudeStudy:
    """Results per training amplitude (V), in the order given.

    Attributes
    ----------
    amplitudes : list of float
    roms : dict of {float: StructureBasedROM}
    n_modes : dict of {float: int}
        POD modes kept by the energy criterion.
    cumulative_energy : dict of {float: ndarray}
        Of the first modes (Fig. 2b).
    tables : dict of {float: ModalTable}
    responses : dict of {float: FrequencyResponse}
        Cl per V^2 at the forcing St (Fig. 3).
    bases : dict of {float: POD}
    """

    amplitudes: list
    roms: dict
    n_modes: dict
    cumulative_energy: dict
    tables: dict
    responses: dict
    bases: dict

    def table(self, n_modes=3):
        """The paper's Table 1: St and 100 xi of the first ``n_modes`` oscillatory modes."""
        head = "V0 [V]  " + "  ".join(f"mode {i + 1}: St    xi(%)" for i in range(n_modes))
        rows = [head]
        for v0 in self.amplitudes:
            t: ModalTable = self.tables[v0].oscillatory()
            cells = [f"{t.strouhal[i]:6.3f} {100 * t.damping_ratio[i]:6.2f}" if i < len(t.strouhal)
                     else "     -      -" for i in range(n_modes)]
            rows.append(f"{v0:6.0f}  " + "        ".join(cells))
        return "\n".join(rows)

    def plot(self, scale=1e12, phi="field", thickness=None):
        """Fig. 2b (cumulative energies) and Fig. 3 (|Cl / Phi|, Phi in ``scale`` units) side
        by side; returns the two axes. ``phi``: "field" (default: Phi = (V/h)^2 in (V/m)^2,
        the reading of docs/control.md) or "voltage" (Phi = V^2 in V^2); see
        :meth:`FrequencyResponse.plot`."""
        from ..plots import _pyplot

        plt = _pyplot()
        _, (ax_e, ax_f) = plt.subplots(1, 2, figsize=(10, 3.5))
        for v0 in self.amplitudes:
            self.bases[v0].plot(ax=ax_e, n=5, label=f"{v0:g} V")
            self.responses[v0].plot(ax=ax_f, label=f"{v0:g} V", scale=scale, phi=phi,
                                    thickness=thickness)
        return ax_e, ax_f


def amplitude_study(cases, *, energy=DEFAULT_ENERGY, strouhal=None, chord, velocity_inf,
                    regularization="gcv", max_modes=None, n_modes=None) -> AmplitudeStudy:
    """Identify one structure-based ROM per amplitude.

    Parameters
    ----------
    cases : dict of {float: dict}
        Per amplitude V0 (V), the arrays of :meth:`StructureBasedROM.identify`: keys
        "displacement", "velocity", "acceleration" (m, m/s, m/s^2; shape (m, N)), "v2" (V^2) and
        "cl" (shape (N,)).
    energy : float
        POD energy criterion (default 0.9995).
    strouhal : array_like, optional
        Forcing Strouhal numbers of the responses (default 0 to 1.6, the sweep's effective
        range, 321 points).
    chord, velocity_inf : float
        c (m), V_inf (m/s).
    max_modes : int, optional
        Cap on the modes the criterion may keep.
    n_modes : int, optional
        Keep exactly this many POD modes instead of the criterion's (e.g. the paper's 3 at
        250 V, to compare Table 1's modes 2 and 3 when the criterion keeps fewer).
    """
    if not isinstance(cases, dict) or not cases:
        raise ValueError("cases must be a non-empty dict of {amplitude: arrays}")
    st = np.linspace(0.0, 1.6, 321) if strouhal is None else np.asarray(strouhal, dtype=float)
    out = AmplitudeStudy([], {}, {}, {}, {}, {}, {})
    for v0, d in cases.items():
        missing = {"displacement", "velocity", "acceleration", "v2", "cl"} - set(d)
        if missing:
            raise ValueError(f"cases[{v0!r}]: missing {sorted(missing)}")
        v0 = float(v0)
        basis = pod(d["displacement"], energy, n_modes=n_modes, name=f"cases[{v0:g}]['displacement']")
        if max_modes is not None and basis.n_modes > max_modes:
            basis = pod(d["displacement"], energy, n_modes=max_modes)
        r = StructureBasedROM.identify(d["displacement"], d["velocity"], d["acceleration"],
                                       d["v2"], d["cl"], basis=basis, regularization=regularization,
                                       chord=chord, velocity_inf=velocity_inf,
                                       training_case={"amplitude_V": v0})
        out.amplitudes.append(v0)
        out.roms[v0] = r
        out.n_modes[v0] = basis.n_modes
        out.cumulative_energy[v0] = basis.cumulative_energy[:max(basis.n_modes, 5)]
        out.tables[v0] = r.modal_table()
        out.responses[v0] = r.frequency_response(st)
        out.bases[v0] = basis
    return out
