"""Synthetic truths for the ROM tests: known 2-mode systems of Eq. 3 and of Eqs. 9-10,
simulated exactly (zero-order hold of the input between samples, scipy's expm), and the
training input of the paper (V = V0 sin(2 pi St_v t*), St_v swept linearly 0 -> 0.4)."""

import numpy as np
import scipy.linalg as sla

CHORD, VELOCITY = 0.03, 1.445  # m, m/s (the paper's case)
DT = 0.02 * CHORD / VELOCITY  # dt* = 0.02 (s)


def rel(a, b):
    """Relative error ||a - b|| / ||b|| (Frobenius)."""
    return np.linalg.norm(np.asarray(a) - b) / np.linalg.norm(b)


def chirp_v2(n_samples, v0=250.0, st_max=0.4, t_star_end=90.0):
    """V^2 (V^2) of the paper's training sweep sampled every dt* = 0.02."""
    t_star = np.arange(n_samples) * 0.02
    st_v = st_max * t_star / t_star_end
    phase = 2 * np.pi * np.cumsum(st_v) * 0.02
    return (v0 * np.sin(phase)) ** 2


def simulate_affine(A, B, b0, v2, x0, dt=DT):
    """x_{k+1} from x' = A x + B u + b0 with u held over each step; states (n, N)."""
    n = A.shape[0]
    aug = np.zeros((n + 2, n + 2))
    aug[:n, :n], aug[:n, n], aug[:n, n + 1] = A * dt, B * dt, b0 * dt
    E = sla.expm(aug)
    Ad, Bd, bd = E[:n, :n], E[:n, n], E[:n, n + 1]
    X = np.empty((n, len(v2)))
    X[:, 0] = x0
    for k in range(len(v2) - 1):
        X[:, k + 1] = Ad @ X[:, k] + Bd * v2[k] + bd
    return X


def eq3_truth():
    """C*, K*, G*, g0, Gamma, Cl0 and orthonormal shapes Phi (40 stations) of a 2-mode Eq. 3."""
    x = np.linspace(0, 1, 40)
    Phi = np.column_stack([np.sin(np.pi * x), np.sin(2 * np.pi * x)])
    Phi /= np.linalg.norm(Phi, axis=0)
    w = 2 * np.pi * np.array([20.0, 50.0])
    K = np.array([[w[0] ** 2, 300.0], [100.0, w[1] ** 2]])
    C = np.array([[2 * 0.05 * w[0], 1.0], [0.5, 2 * 0.02 * w[1]]])
    G = np.array([2e-8, -1.2e-8])
    g0 = np.array([3e-3, 1e-3])
    gamma = np.array([1e-5, 2e-5, 0.3, -0.2, 50.0, 20.0])
    return {"Phi": Phi, "C": C, "K": K, "G": G, "g0": g0, "gamma": gamma, "cl0": 0.4}


def eq3_data(truth, n_samples=4501, v0=250.0):
    n = 2
    C, K, G, g0 = truth["C"], truth["K"], truth["G"], truth["g0"]
    A = np.block([[-C, -K], [np.eye(n), np.zeros((n, n))]])
    v2 = chirp_v2(n_samples, v0)
    x0 = np.concatenate([np.zeros(n), np.linalg.solve(K, g0)])
    q = simulate_affine(A, np.concatenate([G, np.zeros(n)]), np.concatenate([g0, np.zeros(n)]), v2, x0)
    ad, a = q[:n], q[n:]
    add = -C @ ad - K @ a + np.outer(G, v2) + g0[:, None]
    cl = truth["gamma"] @ np.vstack([add, ad, a]) + truth["cl0"]
    Phi = truth["Phi"]
    return {"displacement": Phi @ a, "velocity": Phi @ ad, "acceleration": Phi @ add, "v2": v2, "cl": cl,
                "a": a, "ad": ad, "add": add}


EPS0 = 8.8541878128e-12


def eq9_10_truth():
    """A string (41 stations, the paper's membrane roughly), its 2 vacuum modes, 2 orthonormal
    pressure shapes and a stable, lightly damped 2+2-mode Eq. 10 (units: 1/s and SI)."""
    from dewing import rom

    c = CHORD
    x = np.linspace(0, c, 41)
    # An asymmetric reference camber (peak ahead of mid-chord), so V^2 drives both modes.
    y_ref = 6e-4 * 4 * x * (c - x) / c**2 * (1 + 0.6 * (1 - 2 * x / c))
    string = rom.StringModel(x, 0.111, 4.8e-5, 960.0, 2.7 * EPS0, reference_deflection=y_ref)
    Phi_f = np.linalg.qr(np.column_stack([(1 - x / c) ** 2 + 0.2, np.sin(2 * np.pi * x / c)]))[0]
    return {
        "string": string, "Phi_s": string.modes(2).shapes, "Phi_f": Phi_f,
        "A_p": np.array([[-300.0, 80.0], [-60.0, -500.0]]),
        "B_a": np.array([[2e2, -1e2], [5e1, 1e2]]),
        "C_v": np.array([[3e4, 1e4], [-2e4, -4e4]]),
        "D_d": np.array([[-5e5, 1e5], [1e5, -3e5]]),
        "c0": np.array([300.0, -100.0]),
        "gamma_s": np.array([300.0, 100.0]), "gamma_f": np.array([0.05, 0.02]), "cl0": 0.4,
    }


def eq9_10_monolithic(t):
    """Omega, Sigma, sigma0 of Eq. 12 (Galerkin loads, M_s = I), written out independently."""
    s, Phi_s, Phi_f = t["string"], t["Phi_s"], t["Phi_f"]
    Ks = Phi_s.T @ s.stiffness(0.0) @ Phi_s
    psi = Phi_s.T @ s.electromechanical_load()
    F = Phi_s.T @ s.pressure_load() @ Phi_f
    I, Z = np.eye(2), np.zeros((2, 2))
    Om = np.block([[Z, -Ks, F], [I, Z, Z], [t["C_v"], t["D_d"] - t["B_a"] @ Ks, t["A_p"] + t["B_a"] @ F]])
    Sg = np.concatenate([psi, np.zeros(2), t["B_a"] @ psi])
    return Om, Sg, np.concatenate([np.zeros(4), t["c0"]]), Ks, psi, F


def eq9_10_data(t, n_samples=4501, v0=250.0):
    Om, Sg, s0, Ks, psi, F = eq9_10_monolithic(t)
    v2 = chirp_v2(n_samples, v0)
    q_eq = -np.linalg.solve(Om, s0)
    q = simulate_affine(Om, Sg, s0, v2, q_eq)
    ad, a, af = q[:2], q[2:4], q[4:]
    add = -Ks @ a + F @ af + np.outer(psi, v2)
    adf = t["A_p"] @ af + t["B_a"] @ add + t["C_v"] @ ad + t["D_d"] @ a + t["c0"][:, None]
    cl = t["gamma_s"] @ a + t["gamma_f"] @ af + t["cl0"]
    Ps, Pf = t["Phi_s"], t["Phi_f"]
    return {"displacement": Ps @ a, "velocity": Ps @ ad, "acceleration": Ps @ add,
                "pressure_jump": Pf @ af, "pressure_rate": Pf @ adf, "v2": v2, "cl": cl, "q": q, "q_eq": q_eq}
