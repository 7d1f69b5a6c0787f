"""The one run loop of every model, from Python: a thin wrapper over the C++ loop
(``cpp/dewing/time/run.h``), which steps any model of the stepping protocol and calls its
observers (signals on the input channels, a controller, a recorder, checkpoints, progress)
without Python in the loop. See ``docs/architecture.md``.

Conventions: a run from the model's time t to ``t_end`` takes the smallest number n of steps of
``dt`` with t + n dt >= t_end (to 1e-9 dt). Recorders sample at the start, at the end, and at the first
step ending at or after each multiple of their interval. A checkpoint file holds the model's
state and every observer's; a run started with an existing checkpoint file resumes from it
and takes the same steps, bitwise, as a run that was never interrupted.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

from . import _core
from ._progress import StepProgress
from ._validate import finite, integer, positive

__all__ = ["RunResult", "run", "signal", "read_checkpoint", "write_checkpoint"]

_time = _core.time


def signal(value, t0: float, t_end: float, dt: float, name: str):
    """A C++ ``Signal`` for an input channel: a constant, a callable of the time t (s) sampled
    at the step ends t0 + k dt (linear in between), or a pair (times, values) of samples."""
    if callable(value):
        n = _time.steps_to_reach(t0, t_end, dt)
        t = t0 + dt * np.arange(0, n + 1)
        v = np.array([finite(value(float(tk)), f"{name}({tk:g})") for tk in t])
        return _time.Signal(t, v) if n > 0 else _time.Signal(float(v[0]))
    if isinstance(value, tuple) and len(value) == 2:
        t, v = (np.asarray(a, dtype=float) for a in value)
        if t.ndim != 1 or t.shape != v.shape or t.size == 0:
            raise ValueError(f"{name}: (times, values) must be two 1-D arrays of equal length")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise ValueError(f"{name}: the samples contain NaN or inf")
        if np.any(np.diff(t) <= 0):
            raise ValueError(f"{name}: the sample times must increase strictly")
        return _time.Signal(t, v)
    return _time.Signal(finite(value, name))


@dataclass
class RunResult:
    """What a run recorded: one row per sample (the start included).

    Attributes
    ----------
    time : ndarray, shape (n,)
        Sample times (s).
    outputs : ndarray, shape (n, n_outputs)
        The model's outputs (``fields`` says which columns are which).
    inputs : ndarray, shape (n, n_inputs)
        The input channels in force over the step that ended at each sample.
    iterations, linear_iterations : ndarray, shape (n,)
        Newton and Krylov iterations of the step ending at each sample (0 at the start).
    fields : dict of str to slice
        Columns of ``outputs`` of each output field.
    input_names : list of str
    resumed : bool
        The run started from a checkpoint file.
    halved_steps : int
        Steps taken again in halves after a ConvergenceError (``max_halvings``).
    """

    time: np.ndarray
    outputs: np.ndarray
    inputs: np.ndarray
    iterations: np.ndarray
    linear_iterations: np.ndarray
    fields: dict
    input_names: list
    resumed: bool = False
    halved_steps: int = 0

    def output(self, name: str) -> np.ndarray:
        """The columns of one output field (squeezed for a scalar field)."""
        if name not in self.fields:
            raise ValueError(f"unknown output {name!r}; the run recorded {list(self.fields)}")
        col = self.outputs[:, self.fields[name]]
        return col[:, 0] if col.shape[1] == 1 else col

    def input(self, name: str) -> np.ndarray:
        if name not in self.input_names:
            raise ValueError(f"unknown input {name!r}; the model has {self.input_names}")
        return self.inputs[:, self.input_names.index(name)]


class _PythonObserver(_time.Observer):
    """Calls Python before and/or after each step (slower: for inputs only Python can give)."""

    def __init__(self, before=None, after=None):
        super().__init__()
        self._before, self._after = before, after

    def before_step(self, stepper, k, t_next):
        if self._before is not None:
            self._before(k, t_next)

    def after_step(self, stepper, k, report):
        if self._after is not None:
            self._after(k, report)


def run(core, t_end, dt, *, inputs: Optional[dict] = None, record_every: Optional[float] = None,
        checkpoint=None, checkpoint_every: int = 100, progress: bool = False,
        describe: Optional[Callable] = None, before_step: Optional[Callable] = None,
        after_step: Optional[Callable] = None, controller=None,
        measured: Sequence[str] = (), commanded: Sequence[str] = (),
        metadata: Optional[dict] = None, max_halvings: int = 0) -> RunResult:
    """Advance a C++ stepper (``model._core``) to ``t_end`` (s) in steps of ``dt`` (s).

    Parameters
    ----------
    core : dewing._core.time.Stepper
    inputs : dict of str to float, callable or (times, values)
        Signals on the model's input channels (see :func:`signal`).
    record_every : float, optional
        Sampling interval of the recorder (s); None: every step.
    checkpoint : str or Path, optional
        Checkpoint file, written atomically every ``checkpoint_every`` steps and at the end;
        if it exists, the run resumes from it (same model and dt). The file records the code
        version and ``metadata`` (str -> str, e.g. the case); a file written with other values
        is refused, naming them (a resumed run is bitwise the same only with the same code).
    progress : bool
        A tqdm bar (a line every 10 % without tqdm); ``describe(stepper, report)`` gives its text.
    before_step, after_step : callable, optional
        ``before_step(k, t_next)``, ``after_step(k, report)``: Python called at every step
        (slower; for what the C++ loop cannot do alone).
    controller : dewing._core.time.Controller, optional
        A controller in the loop, fed with the ``measured`` outputs, setting the ``commanded``
        inputs before every step.
    max_halvings : int
        A step that fails to converge (ConvergenceError) is taken again as two of dt/2, each
        of which may be halved again, down to dt / 2**max_halvings (0, the default here: no
        retry). The inputs are held over the parts, the observers see one step, and the
        recorded iterations are those of all the parts. If the smallest part fails too, the
        model is left as it was before the step and the error is raised.
    """
    if not isinstance(core, _time.Stepper):  # a model that wraps one: its stepper
        inner = getattr(core, "_core", None)
        if not isinstance(inner, _time.Stepper):
            raise TypeError(f"core must be a stepper (dewing._core.time.Stepper, a model's "
                            f"._core), got {type(core).__name__}")
        core = inner
    t_end, dt = finite(t_end, "t_end"), positive(dt, "dt")
    checkpoint_every = integer(checkpoint_every, "checkpoint_every", minimum=1)
    max_halvings = integer(max_halvings, "max_halvings", minimum=0, maximum=30)
    names = list(core.input_names())
    observers = []
    if before_step is not None or after_step is not None:
        observers.append(_PythonObserver(before_step, after_step))
    for name, value in (inputs or {}).items():
        if name not in names:
            raise ValueError(f"unknown input {name!r}; the model has {names}")
        observers.append(_time.SignalInput(names.index(name), signal(value, core.time, t_end, dt, name)))
    interval = 0.0 if record_every is None else positive(record_every, "record_every")
    recorder = _time.Recorder(interval)
    observers.append(recorder)  # before the controller: it records the inputs in force
    if controller is not None:
        idx_y = [core.output_index(n) for n in measured]
        idx_u = [core.input_index(n) for n in commanded]
        observers.append(_time.ControllerHook(controller, idx_y, idx_u))
    total = _time.steps_to_reach(core.time, t_end, dt)
    bar = StepProgress(total, progress)
    if progress:
        text = describe or (lambda s, r: f"t = {s.time:.4g} s, {r.iterations} its")
        observers.append(_time.Progress(lambda done, n, s, r: bar.update(done, lambda: text(s, r)), 0.2))
    writer = None
    if checkpoint is not None:
        from . import __version__

        meta = {"dewing_version": __version__}
        for key, value in (metadata or {}).items():
            if not isinstance(key, str) or not isinstance(value, str):
                raise ValueError("metadata must map strings to strings")
            meta[key] = value
        writer = _time.CheckpointWriter(str(Path(checkpoint)), checkpoint_every, meta)
    try:
        rep = _time.run(core, t_end, dt, observers, writer, max_halvings)
    finally:
        bar.close()
    fields, off = {}, 0
    for f in core.output_fields():
        fields[f.name] = slice(off, off + f.size)
        off += f.size
    # The recorder's getters return fresh arrays (pybind11 hands over the C++ copy): asarray,
    # not a second copy (np.array of the record cost more than a 17-state ROM run itself).
    return RunResult(np.asarray(recorder.time()), np.asarray(recorder.outputs()),
                     np.asarray(recorder.inputs()), np.asarray(recorder.iterations()).astype(int),
                     np.asarray(recorder.linear_iterations()).astype(int), fields, names,
                     bool(rep.resumed), int(rep.halved_steps))


def write_checkpoint(path, checkpoint):
    """Write a C++ checkpoint (named arrays) to ``path`` atomically."""
    _time.write_checkpoint(str(path), checkpoint)


def read_checkpoint(path):
    """Read a checkpoint file; ValueError naming the file if it is missing, truncated or not
    a dewing checkpoint."""
    return _time.read_checkpoint(str(path))
