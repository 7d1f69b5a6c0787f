"""Geometry of the fluid mesh about the membrane wing (used by ``dewing.fv.membrane_mesh``).

The body is a *stadium*: flat upper and lower surfaces y = +-r over 0 <= x <= c (r = t / 2, half
the membrane thickness) closed by semicircular rigid supports of radius r centred at (0, 0) and
(c, 0). Every curve at a distance d from it is again a stadium, of half-thickness R = r + d,
which is what the grid is built on: grid line j is the exact offset of the body at the wall
distance d_j, so the first-cell height and the far-field distance hold everywhere, and the
curves are nested and convex by construction. Along each offset the nodes keep their order;
only their spacing changes from one offset to the next (see ``membrane_mesh``).

Arc length s on a stadium of half-thickness R runs counter-clockwise from the downstream tip
(c + R, 0): the upper quarter of the trailing-edge cap, the upper flat side from x = c to 0, the
leading-edge cap, the lower flat side from x = 0 to c, the lower quarter of the trailing-edge
cap. A wall node's normal line meets the offset R at s = a + b R, with (a, b) = (0, theta),
(c - x, pi / 2), (c, theta), (c + x, 3 pi / 2), (2 c, theta) on those five pieces (theta the
cap angle about the cap's centre, x the chordwise position).
"""

from __future__ import annotations

import math

import numpy as np


def perimeter(chord, R):
    """Perimeter 2 c + 2 pi R (m) of the stadium of half-thickness R."""
    return 2.0 * chord + 2.0 * math.pi * R if np.isscalar(R) else 2.0 * chord + 2.0 * np.pi * R


def point(s, chord, R):
    """Points (..., 2) (m) at arc length s on the stadium of half-thickness R (broadcast)."""
    c = chord
    s, R = np.broadcast_arrays(np.asarray(s, dtype=float), np.asarray(R, dtype=float))
    s = np.mod(s, 2 * c + 2 * np.pi * R)
    q = 0.5 * np.pi * R
    x = np.empty_like(s)
    y = np.empty_like(s)
    # Pieces in the order of the arc length (see the module docstring).
    k0 = s < q
    k1 = (s >= q) & (s < q + c)
    k2 = (s >= q + c) & (s < 3 * q + c)
    k3 = (s >= 3 * q + c) & (s < 3 * q + 2 * c)
    k4 = s >= 3 * q + 2 * c
    th = s / np.where(R > 0, R, 1.0)
    x[k0] = c + R[k0] * np.cos(th[k0])
    y[k0] = R[k0] * np.sin(th[k0])
    x[k1] = c - (s[k1] - q[k1])
    y[k1] = R[k1]
    th2 = (s - c) / np.where(R > 0, R, 1.0)
    x[k2] = R[k2] * np.cos(th2[k2])
    y[k2] = R[k2] * np.sin(th2[k2])
    x[k3] = s[k3] - 3 * q[k3] - c
    y[k3] = -R[k3]
    th4 = (s - 2 * c) / np.where(R > 0, R, 1.0)
    x[k4] = c + R[k4] * np.cos(th4[k4])
    y[k4] = R[k4] * np.sin(th4[k4])
    return np.stack([x, y], axis=-1)


def arclength(p, chord, R):
    """Arc length (m) of points p (..., 2) lying on the stadium of half-thickness R."""
    c = chord
    x, y = p[..., 0], p[..., 1]
    R = np.broadcast_to(np.asarray(R, dtype=float), x.shape)
    q = 0.5 * np.pi * R
    s = np.empty_like(x)
    flat = (x >= 0) & (x <= c)
    up = flat & (y > 0)
    lo = flat & (y <= 0)
    s[up] = q[up] + (c - x[up])
    s[lo] = 3 * q[lo] + c + x[lo]
    te = x > c
    th = np.mod(np.arctan2(y[te], x[te] - c), 2 * np.pi)
    s[te] = np.where(th <= 0.5 * np.pi + 1e-12, R[te] * th, 2 * c + R[te] * th)
    le = x < 0
    s[le] = c + R[le] * np.mod(np.arctan2(y[le], x[le]), 2 * np.pi)
    return s


def distance(p, chord, r):
    """Distance (m) of points p (..., 2) from the stadium body of half-thickness r (outside)."""
    xs = np.clip(p[..., 0], 0.0, chord)
    return np.hypot(p[..., 0] - xs, p[..., 1]) - r


def elliptic_angle(p, chord, r):
    """Elliptic angle nu in [0, 2 pi) of points p about the foci at the body's tips (-r, 0) and
    (c + r, 0): x = c/2 + A cosh(mu) cos(nu), y = A sinh(mu) sin(nu), A = c/2 + r."""
    a = 0.5 * chord + r
    xc = p[..., 0] - 0.5 * chord
    d1 = np.hypot(xc - a, p[..., 1])
    d2 = np.hypot(xc + a, p[..., 1])
    nu = np.arccos(np.clip((d2 - d1) / (2 * a), -1.0, 1.0))
    return np.where(p[..., 1] < 0, 2 * np.pi - nu, nu)


def hyperbola_arclength(nu, chord, r, R):
    """Arc length on the offset R where the confocal hyperbola of angle nu (foci at the tips)
    crosses it. nu (n,), R (m,): returns (m, n). The hyperbola leaves the focal segment, which
    lies inside the body, and its distance from the body grows along it: one crossing, found
    by bisection on the hyperbolic parameter."""
    a = 0.5 * chord + r
    nu = np.asarray(nu, dtype=float)[None, :]
    R = np.asarray(R, dtype=float)[:, None]
    lo = np.zeros(np.broadcast(nu, R).shape)
    hi = np.broadcast_to(np.arcsinh((R + chord) / a) + 1.0, lo.shape).copy()

    def h(m):
        return np.stack([0.5 * chord + a * np.cosh(m) * np.cos(nu), a * np.sinh(m) * np.sin(nu)],
                        axis=-1)

    for _ in range(64):
        m = 0.5 * (lo + hi)
        outside = distance(h(m), chord, 0.0) > R
        hi = np.where(outside, m, hi)
        lo = np.where(outside, lo, m)
    return arclength(_project(h(0.5 * (lo + hi)), chord, R), chord, R)


def ray_arclength(psi, centre_x, chord, R):
    """Arc length on the offset R where the ray from (centre_x, 0) at angle psi (rad) crosses
    it (the stadium is star-shaped about any point of its axis between the cap centres)."""
    psi, R = np.broadcast_arrays(np.asarray(psi, dtype=float), np.asarray(R, dtype=float))
    d = np.stack([np.cos(psi), np.sin(psi)], axis=-1)
    # Flat sides: y = +-R.
    sy = np.where(np.abs(d[..., 1]) > 1e-300, d[..., 1], 1e-300)
    t_flat = R / np.abs(sy)
    x_flat = centre_x + t_flat * d[..., 0]
    # Caps: |o + t d - (xc, 0)| = R with o = (centre_x, 0).
    xcap = np.where(x_flat > chord, chord, 0.0)
    ox = centre_x - xcap
    b = ox * d[..., 0]
    t_cap = -b + np.sqrt(np.maximum(b * b - (ox * ox - R * R), 0.0))
    t = np.where((x_flat >= 0) & (x_flat <= chord), t_flat, t_cap)
    p = np.stack([centre_x + t * d[..., 0], t * d[..., 1]], axis=-1)
    return arclength(_project(p, chord, R), chord, R)


def _project(p, chord, R):
    """The closest point on the offset R to points p near it (removes round-off)."""
    xs = np.clip(p[..., 0], 0.0, chord)
    v = np.stack([p[..., 0] - xs, p[..., 1]], axis=-1)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    n = np.where(n > 0, n, 1.0)
    return np.stack([xs, np.zeros_like(xs)], axis=-1) + v / n * np.asarray(R)[..., None]


def two_sided_spacing(n, length, end_spacing, growth=1.15):
    """n + 1 stations from 0 to ``length`` (m), symmetric, with the first and last intervals
    equal to ``end_spacing``: the intervals grow geometrically by ``growth`` from each end up
    to a constant middle spacing (found so that they add up to ``length``); uniform if
    ``end_spacing`` is not smaller than length / n. When even unbounded growth at ``growth``
    falls short of ``length`` (few stations), the growth ratio is raised instead."""
    if end_spacing >= length / n:
        return length * np.arange(n + 1) / n
    m = np.arange(n)
    steps = np.minimum(m, n - 1 - m)

    def total(q, cap):
        return float(np.sum(np.minimum(end_spacing * q**steps, cap)))

    if total(growth, np.inf) >= length:
        lo, hi = end_spacing, length
        for _ in range(200):
            cap = 0.5 * (lo + hi)
            lo, hi = (cap, hi) if total(growth, cap) < length else (lo, cap)
        dx = np.minimum(end_spacing * growth**steps, 0.5 * (lo + hi))
    else:
        lo, hi = growth, 2.0 * growth
        while total(hi, np.inf) < length:
            hi *= 2.0
        for _ in range(200):
            q = 0.5 * (lo + hi)
            lo, hi = (q, hi) if total(q, np.inf) < length else (lo, q)
        dx = end_spacing * (0.5 * (lo + hi)) ** steps
    x = np.concatenate([[0.0], np.cumsum(dx)])
    x *= length / x[-1]  # round-off of the bisection
    x = 0.5 * (x + (length - x[::-1]))  # exact symmetry
    x[0], x[-1] = 0.0, length
    return x


def smoothstep(u):
    """3 u^2 - 2 u^3 clipped to [0, 1]: a blend with zero slope at both ends."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)
