"""Plots of results. Compute apart from plotting: these only draw result objects, which
delegate their ``.plot()`` methods here (python-control style)."""

import numpy as np

__all__ = [
    "closed_loop_plot",
    "flow_history_plot",
    "frequencies_plot",
    "frequency_response_plot",
    "gain_sweep_plot",
    "modes_plot",
    "pod_energy_plot",
    "pod_modes_plot",
    "static_shapes_plot",
    "surface_plot",
    "time_history_plot",
]


def _pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            import IPython  # noqa: F401

            if IPython.get_ipython() is None:
                matplotlib.use("Agg")
        except ImportError:
            matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def static_shapes_plot(states, labels=None, ax=None):
    """Mid-surface deflection y/c against x/c for a sequence of StaticState."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.5))
    for k, s in enumerate(states):
        c = s.model.membrane.chord
        ax.plot(s.x / c, s.deflection / c, label=None if labels is None else labels[k])
    ax.set_xlabel("x / c")
    ax.set_ylabel("deflection / c")
    ax.grid(True, alpha=0.3)
    if labels is not None:
        ax.legend()
    return ax


def frequencies_plot(voltages, frequencies, ax=None, velocity=None, chord=None):
    """Natural frequencies (Hz) against voltage (V); ``frequencies`` is (n_voltages, n_modes)
    with NaN where the membrane is slack. With ``velocity`` and ``chord`` a second axis gives
    St = f c / V."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 3.5))
    f = np.asarray(frequencies, dtype=float)
    for k in range(f.shape[1]):
        ax.plot(voltages, f[:, k], "o-", label=f"mode {k + 1}")
    ax.set_xlabel("voltage (V)")
    ax.set_ylabel("frequency in vacuum (Hz)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    if velocity is not None and chord is not None:
        sec = ax.secondary_yaxis("right", functions=(lambda x: x * chord / velocity,
                                                      lambda s: s * velocity / chord))
        sec.set_ylabel("St = f c / V∞")
    return ax


def modes_plot(modes, ax=None):
    """The mode shapes of a :class:`dewing.Modes` against x / c, labelled with their frequencies."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3))
    c = modes.state.model.membrane.chord
    for k, f in enumerate(modes.frequencies):
        ax.plot(modes.x / c, modes.shapes[k], label=f"mode {k + 1}: {f:.2f} Hz")
    ax.set_xlabel("x / c")
    ax.set_ylabel("out-of-plane shape")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return ax


def time_history_plot(history, station=None, ax=None):
    """Deflection / c of a :class:`dewing.TimeHistory` at one station (default: the one nearest
    mid-chord) against t (s)."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3))
    j = int(np.argmin(np.abs(history.x - 0.5 * history.chord))) if station is None else station
    ax.plot(history.time, history.deflection[:, j] / history.chord)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"deflection / c at x/c = {history.x[j] / history.chord:.2f}")
    ax.grid(True, alpha=0.3)
    return ax


def flow_history_plot(history, ax=None, coefficients=("cl", "cd")):
    """Coefficients of a :class:`dewing.fv.FlowHistory` against t* = t V / c."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3))
    for name in coefficients:
        ax.plot(history.time_convective, getattr(history, name), label=name)
    ax.set_xlabel("t* = t V / c")
    ax.set_ylabel("coefficient")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return ax


def surface_plot(surface, chord, ax=None, quantity="cp"):
    """A wall distribution of a :class:`dewing.fv.SurfaceData` (``quantity`` "cp" or "cf")
    against x / c; cp is drawn with the suction side up (-cp)."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3))
    x = surface.centre[:, 0] / chord
    if quantity == "cp":
        ax.plot(x, -surface.cp, ".-", ms=2)
        ax.set_ylabel("-cp")
    elif quantity == "cf":
        ax.plot(x, surface.cf, ".-", ms=2)
        ax.set_ylabel("cf")
    else:
        raise ValueError(f"quantity must be 'cp' or 'cf', got {quantity!r}")
    ax.set_xlabel("x / c")
    ax.grid(True, alpha=0.3)
    return ax


def pod_energy_plot(basis, ax=None, n=None, label=None):
    """Cumulative energy of a :class:`~dewing.rom.POD` against the number of modes (the paper's
    Fig. 2b), with the criterion as a dashed line."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 3.5))
    k = len(basis.cumulative_energy) if n is None else min(int(n), len(basis.cumulative_energy))
    modes = np.arange(1, k + 1)
    ax.plot(modes, 100 * basis.cumulative_energy[:k], "o-", label=label)
    ax.axhline(100 * basis.energy_criterion, ls="--", color="0.5", lw=1)
    ax.set_xlabel("number of modes")
    ax.set_ylabel("cumulative energy (%)")
    ax.grid(True, alpha=0.3)
    if label is not None:
        ax.legend()
    return ax


def pod_modes_plot(bases, x, chord, n=4, axes=None):
    """The first ``n`` modes of POD bases against x/c, one panel a mode (the paper's Fig. 2a).

    ``bases``: {label: :class:`~dewing.rom.POD`} (e.g. one per training amplitude; label None
    for no legend); ``x``: the stations (m), shape (m,); ``chord`` (m). Each mode is drawn as its
    rms contribution to its record over the chord, sigma_i phi_i / (sqrt(N) c) (N snapshots;
    the unit mode phi_i if N is unknown), its sign chosen so that its largest value is positive:
    the amplitudes then compare across records (proportional to V0^2 where the problem is
    weakly nonlinear, the paper's section IV.A). Modes a basis did not keep are left out.
    Returns the array of axes."""
    plt = _pyplot()
    x = np.asarray(x, dtype=float)
    if axes is None:
        _, axes = plt.subplots(1, n, figsize=(2.6 * n, 2.8), sharex=True, squeeze=False)
        axes = axes[0]
    for label, b in bases.items():
        if b.modes.shape[0] != x.size:
            raise ValueError(f"x: {x.size} stations, the modes have {b.modes.shape[0]} rows")
        for i, ax in enumerate(axes[: min(n, b.modes.shape[1])]):
            phi = b.modes[:, i] * np.sign(b.modes[np.argmax(np.abs(b.modes[:, i])), i])
            amp = b.singular_values[i] / np.sqrt(b.n_snapshots) if b.n_snapshots else 1.0
            ax.plot(x / chord, amp * phi / chord, label=None if label is None else str(label))
    for i, ax in enumerate(axes):
        ax.set_title(f"mode {i + 1}", fontsize=9)
        ax.set_xlabel("x/c")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("rms deflection / c")
    if any(label is not None for label in bases):
        axes[0].legend(fontsize=7)
    return axes


def frequency_response_plot(response, ax=None, label=None, scale=1.0, unit=None):
    """|response| * scale against the forcing St of a :class:`~dewing.rom.FrequencyResponse`
    (the paper's Fig. 3: :meth:`~dewing.rom.FrequencyResponse.plot` gives the scale and
    ``unit``, the text of Phi's unit on the axis)."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(response.strouhal, scale * response.magnitude, label=label)
    ax.set_xlabel("St")
    if unit is None:
        unit = "" if scale == 1.0 else f"{scale:g} V^2"
    ax.set_ylabel(f"|{response.output} / Phi|" + (f" (Phi in {unit})" if unit else ""))
    ax.grid(True, alpha=0.3)
    if label is not None:
        ax.legend()
    return ax


def _closed_loop_axes(axes):
    plt = _pyplot()
    if axes is None:
        _, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    return np.asarray(axes)


def closed_loop_plot(response, axes=None, label=None, **kwargs):
    """|H1|, |H2| (top) and their phases in degrees (bottom) against St, from a
    ``dewing.control.FrequencyResponse`` (the layout of the paper's Figs. 8 and 9). The
    disturbance's open loop |H2_open| is drawn dashed (1 for an output disturbance)."""
    axes = _closed_loop_axes(axes)
    m1, m2 = response.magnitude()
    p1, p2 = response.phase_deg()
    for ax, y in zip(axes.ravel(), (m1, m2, p1, p2)):
        ax.semilogx(response.strouhal, y, label=label, **kwargs)
        ax.grid(True, which="both", alpha=0.3)
    open_lines = [ln for ln in axes[0, 1].lines if ln.get_label() == "open loop"]
    if not open_lines:
        axes[0, 1].semilogx(response.strouhal, np.abs(response.H2_open), "k--", lw=0.8, label="open loop")
    axes[0, 0].set_ylabel("|H1| (Cl_ref -> Cl)")
    axes[0, 1].set_ylabel("|H2| (disturbance -> Cl)")
    axes[1, 0].set_ylabel("phase H1 (deg)")
    axes[1, 1].set_ylabel("phase H2 (deg)")
    for ax in axes[1]:
        ax.set_xlabel("St = f c / V∞")
    if label is not None:
        axes[0, 0].legend(fontsize=8)
    return axes


def gain_sweep_plot(sweep, axes=None, selected=None):
    """The closed-loop curves of a ``dewing.control.GainSweep``, one per value (unstable ones
    dotted), ``selected`` (a swept value) drawn thick."""
    axes = _closed_loop_axes(axes)
    for v, r, ok in zip(sweep.values, sweep.responses, sweep.stable):
        thick = selected is not None and np.isclose(v, selected)
        closed_loop_plot(r, axes=axes, label=f"{sweep.name} = {v:.3g}" + ("" if ok else " (unstable)"),
                         ls="-" if ok else ":", lw=2.2 if thick else 1.0)
    return axes
