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
