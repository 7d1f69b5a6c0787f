"""The plant a controller is designed on: a ``control.StateSpace``, or any model with a
``to_statespace()`` method (the ROM's ``StateSpaceROM``), input 0 V^2 (V^2) and output 0 Cl."""


def as_statespace(plant, name="plant"):
    """``plant`` as a continuous or discrete ``control.StateSpace``; TypeError if it is
    neither a StateSpace nor has ``to_statespace()``, ValueError if it names a "cl" output that is not
    output 0 (the designs take output 0 as the lift)."""
    import control

    if not isinstance(plant, control.StateSpace) and hasattr(plant, "to_statespace"):
        plant = plant.to_statespace()
    if not isinstance(plant, control.StateSpace):
        raise TypeError(f"{name} must be a control.StateSpace or have a to_statespace() method, "
                         f"got {type(plant).__name__}")
    labels = [str(s).lower() for s in getattr(plant, "output_labels", [])]
    if "cl" in labels and labels[0] != "cl":
        raise ValueError(f"{name}: output 0 must be the lift (the designs control output 0); this "
                         f"plant's outputs are {plant.output_labels}")
    return plant


def flow_scales(plant, velocity=None, chord=None):
    """(velocity, chord) (m/s, m) for St and t* = t V / c: the given ones, else the plant's own
    (a ROM's ``velocity`` and ``chord``, those of its training run), else the paper's 1.445 m/s
    and 0.03 m. ValueError naming the argument unless positive and finite."""
    from .._validate import positive
    from .units import PAPER_CHORD, PAPER_VELOCITY

    v = velocity if velocity is not None else getattr(plant, "velocity", None)
    c = chord if chord is not None else getattr(plant, "chord", None)
    return (positive(PAPER_VELOCITY if v is None else v, "velocity"),
            positive(PAPER_CHORD if c is None else c, "chord"))
