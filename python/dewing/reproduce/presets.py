"""The presets of the reproduction pipeline: which full-order runs, on which mesh, for how long.

``quick`` runs the whole chain in minutes (coarse mesh, short runs: a first look and CI);
``paper`` uses the converged mesh and the paper's durations (hours to days); ``tiny`` is the
test suite's (a 768-cell mesh, ten elements, one or three convective times per run: the chain
in about a minute, its numbers meaningless). docs/reproduce.md gives the measured costs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["Preset", "PRESETS", "PUBLIC_PRESETS"]


@dataclass(frozen=True)
class Preset:
    """One preset.

    Attributes
    ----------
    name : str
    description : str
    case : dict
        Overrides of :data:`dewing.case.DEFAULT_CASE` shared by every full-order run
        (``[membrane]``, ``[mesh]``, ``[coupling]``, ``[run]`` dt / record_every /
        checkpoint_every); a user's case file is applied on top.
    training_amplitudes : tuple of float
        V0 (V) of the chirp training runs (the paper's 150, 250, 500 V; 500 V is above this
        membrane's slack voltage and 400-450 V go slack dynamically: 350 V is run in its place,
        docs/rom.md).
    chirp_duration, chirp_strouhal_end : float
        T* of the chirp and the voltage's final St (read literally: V^2 reaches twice it).
    validation_duration : float
        T* of the held-out Fig. 5 run (V = 250 sin(2 pi 0.08 t*)); 0: none.
    half_electrode : bool
        Also the Fig. 6 run (the same voltage on the first half of the chord).
    scenarios : dict
        Closed-loop scenario name (``dewing.control.scenarios.PAPER_SCENARIOS``) -> duration
        (c/V) of its full-order runs.
    controllers : tuple of str
        Of "open", "pid", "lqg".
    rom_quick : bool
        The ROM study's coarse frequency grid (81 points, not 321).
    """

    name: str
    description: str
    case: dict
    training_amplitudes: tuple
    chirp_duration: float
    chirp_strouhal_end: float = 0.4
    validation_duration: float = 0.0
    half_electrode: bool = False
    scenarios: dict = field(default_factory=dict)
    controllers: tuple = ("open", "pid", "lqg")
    rom_quick: bool = False

    def as_dict(self):
        from dataclasses import asdict

        return asdict(self)


_RUN = {"dt": 0.02, "record_every": 0.02, "checkpoint_every": 100}

PRESETS = {
    "quick": Preset(
        "quick", "coarse mesh (2 400 cells), 40 elements, dt* 0.02, 20 c/V chirps, short "
        "closed-loop runs: the whole chain in minutes",
        {"membrane": {"n_chord": 40}, "mesh": {"preset": "coarse"},
         "coupling": {"tolerance": 1e-5}, "run": dict(_RUN)},
        training_amplitudes=(150.0, 250.0, 350.0), chirp_duration=20.0,
        validation_duration=20.0, half_electrode=False,
        scenarios={"step": 10.0, "sine_st0.04": 25.0, "gust_st0.02_0.4deg": 50.0}),
    "paper": Preset(
        "paper", "the converged mesh (25 920 cells), 200 elements, dt* 0.01, the paper's "
        "T* = 90 chirps and its closed-loop durations",
        {"membrane": {"n_chord": 200}, "mesh": {"preset": "paper"},
         "coupling": {"tolerance": 1e-5},
         "run": {"dt": 0.01, "record_every": 0.02, "checkpoint_every": 100}},
        training_amplitudes=(150.0, 250.0, 350.0), chirp_duration=90.0,
        validation_duration=60.0, half_electrode=True,
        scenarios={"step": 40.0, "sine_st0.02": 60.0, "sine_st0.04": 40.0, "gust_slow": 100.0,
                   "gust_st0.02_0.1deg": 75.0, "gust_st0.02_0.4deg": 75.0}),
    "tiny": Preset(
        "tiny", "the test suite's: 768 cells, 10 elements, runs of 1-3 c/V (numbers "
        "meaningless, every stage exercised)",
        {"membrane": {"n_chord": 10},
         "mesh": {"preset": "coarse", "n_around": 48, "n_across": 16, "first_cell_height": 4e-4,
                  "far_field_chords": 8.0},
         "coupling": {"tolerance": 1e-5},
         "run": {"dt": 0.02, "record_every": 0.02, "checkpoint_every": 20}},
        training_amplitudes=(150.0, 250.0), chirp_duration=3.0, validation_duration=2.0,
        scenarios={"step": 1.0, "gust_st0.02_0.4deg": 1.0}, rom_quick=True),
}

#: The presets a user picks from the command line (``tiny`` is for the tests, but allowed).
PUBLIC_PRESETS = ("quick", "paper")
