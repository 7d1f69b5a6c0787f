"""Shared fixtures: expensive models are built once per session (STYLE.md, point 12)."""

import pytest
from scipy.optimize import brentq

import dewing


@pytest.fixture(scope="session")
def reference_model():
    """The paper's reference membrane at the default mesh (800 elements)."""
    model = dewing.StructuralModel(dewing.Membrane())
    model.prestressed  # noqa: B018 - solve once here
    return model


def analytic_strip(material, lx, ls):
    """Closed-form homogeneous Gent strip held at stretches lx (chord) and ls (span) with a
    traction-free top: returns (thickness stretch, chordwise Cauchy stress in Pa)."""

    def stress(l2, comp):
        lam = (lx, l2, ls)
        J = lx * l2 * ls
        I1 = lx**2 + l2**2 + ls**2
        g = 1.0 - (J ** (-2.0 / 3.0) * I1 - 3.0) / material.jm
        return material.mu / g * J ** (-5.0 / 3.0) * (lam[comp] ** 2 - I1 / 3.0) + 2 * material.bulk * (J - 1)

    lh = brentq(lambda l2: stress(l2, 1), 0.5 / (lx * ls), 1.5 / (lx * ls), xtol=1e-15, rtol=1e-15)
    return lh, stress(lh, 0)


@pytest.fixture(scope="session")
def strip():
    return analytic_strip


def small_coupled_case(n_chord, *, n_around, n_across, far_field_chords):
    """A membrane of n_chord elements on end faces and the flow about it at the paper's
    conditions on a small O-grid (first cell 0.3 mm): (structural model, flow solver)."""
    from dewing import fsi

    m = dewing.StructuralModel(dewing.Membrane(n_chord=n_chord, supports="end_faces"))
    mesh = fsi.coupled_mesh(m, None, n_around=n_around, n_across=n_across,
                            first_cell_height=3e-4, far_field_chords=far_field_chords)
    cond = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=4.0)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    return m, dewing.FlowSolver(mesh, cond, bcs)


@pytest.fixture(scope="session")
def coupled_case():
    """The paper's conditions on a small O-grid (10 chords, 1 536 cells) about a 60-element
    membrane on end-face supports, at its quasi-steady equilibrium (about 15 s): (structural
    model, flow solver, coupled model, structural state, flow snapshot). Tests that step it
    restore the flow snapshot first and build their own CoupledModel from the state."""
    m, flow = small_coupled_case(60, n_around=64, n_across=24, far_field_chords=10.0)
    cm = dewing.CoupledModel(m, flow, tolerance=1e-5)
    state = cm.solve_quasi_steady(voltage=0.0, tolerance=1e-4)
    return m, flow, cm, state, flow.save()


@pytest.fixture(scope="session")
def reproduced_tiny(tmp_path_factory):
    """The reproduction pipeline's whole chain on the test preset ``tiny`` (768 cells, ten
    elements, runs of 1-3 c/V; about a minute on two workers), run once: the pipeline's tests
    and notebooks 03-05 read it. Returns ``dewing.reproduce.Results``."""
    from dewing.reproduce import reproduce

    out = tmp_path_factory.mktemp("reproduce") / "tiny"
    return reproduce("tiny", out, workers=2, log=lambda *a: None)
