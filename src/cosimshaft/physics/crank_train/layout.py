"""Sizes and vector layouts of the crank-train stepper: the input vector u, the state x,
the outputs y and the parameter vector p (what the generated code takes at run time)."""
from __future__ import annotations

import numpy as np

# ---- sizes ---------------------------------------------------------------------------------
N_THROWS = 4
N_JOURNALS = 4
N_CHAIN = 2 + N_THROWS
BEARING_PORTS = ("Fx", "Fy", "Kxx", "Kxy", "Kyx", "Kyy", "Cxx", "Cxy", "Cyx", "Cyy")
N_MODES = 6               # fixed-interface modes of the reduced shaft (states; inert when lumped)
N_SHAFT = 1 + N_THROWS    # physical DOFs of the shaft block: hub_c, throws
N_FE_JOURNALS = 5         # main journals of the FE shaft: 1…4 on the bearing ports, 5 on bearing 4's film
N_LAT = 2 * N_FE_JOURNALS  # the FE body's journal coordinates (x, y per journal, body frame)
N_BODY_MODES = 12         # fixed-interface modes of the spinning FE body
N_BODY_EXTRA = 2 * N_THROWS + N_BODY_MODES   # its pin coordinates and modes (states beyond the journals')

# ---- input vector u ------------------------------------------------------------------------
NU = 2 + N_THROWS + len(BEARING_PORTS) * N_JOURNALS + 4 * N_JOURNALS + 2 + 2 * N_THROWS
# u layout: φ_m, ω_m, F_gas (4), bearing ports (4 × 10), journal reference states (4 × 4),
# the frame's reference angle and speed (hub_c: the FE body's journal states are in its
# spinning frame), gas-force slopes dF/dx (4), piston reference positions x_k (4, the gas
# FMU's x input)
_U_SLOPE = 2 + N_THROWS + len(BEARING_PORTS) * N_JOURNALS + 4 * N_JOURNALS + 2
_U_XREF = _U_SLOPE + N_THROWS


def u_index():
    """Names of the entries of the input vector u (order of the stepper)."""
    names = ["phi_motor", "omega_motor"] + [f"F_gas_{i + 1}" for i in range(N_THROWS)]
    for j in range(N_JOURNALS):
        names += [f"{p}_{j + 1}" for p in BEARING_PORTS]
    for j in range(N_JOURNALS):
        names += [f"{p}_ref_{j + 1}" for p in ("x", "y", "vx", "vy")]
    names += ["phi_ref_frame", "omega_ref_frame"]
    names += [f"dFdx_{i + 1}" for i in range(N_THROWS)]
    names += [f"xp_ref_{i + 1}" for i in range(N_THROWS)]
    return names


# ---- parameter vector p --------------------------------------------------------------------
_PSCALARS = ["r", "l", "J_hub_motor", "J_hub_crank", "k_motor_shaft", "c_motor_shaft", "k_coupling",
             "c_coupling", "g", "R_pin", "L_pin", "C_max", "h_max",
             "mu_s", "mu_d", "v_s", "v_d", "K_rub", "C_rub", "mu_rub", "E_eff", "film"]
_PARRAYS = [("m_rec", 4), ("m_rot", 4), ("crank_phase", 4), ("cyl_angle", 4),
            ("c_abs", 4), ("m_journal", 4), ("c_bearing", 4),
            ("clearance", 4), ("model", 4), ("restitution", 4), ("m_small_end", 4), ("K_ln", 4),
            ("shaft_S", N_SHAFT ** 2), ("shaft_Mbm", N_SHAFT * N_MODES), ("shaft_K", N_SHAFT ** 2),
            ("shaft_C", N_SHAFT ** 2), ("shaft_w2", N_MODES), ("shaft_cm", N_MODES),
            ("body_on", 1), ("body_beta", 1), ("body_flex", N_LAT ** 2), ("body_mu", 3)]
NP = len(_PSCALARS) + sum(n for _, n in _PARRAYS)


def param_index(name: str, k: int = 0) -> int:
    """Position of entry k of parameter ``name`` in the parameter vector."""
    if name in _PSCALARS:
        return _PSCALARS.index(name)
    i = len(_PSCALARS)
    for n, size in _PARRAYS:
        if n == name:
            return i + k
        i += size
    raise KeyError(name)


#: the parameter that selects the compiled stepper's variant: 1 ⇔ fe (the spinning FE body)
P_LATERAL = param_index("body_on")


def _unpack(P):
    """The parameter vector P (numbers or CasADi symbols) by name: scalars as entries,
    arrays as lists of entries (the matrices row-major)."""
    d, i = {}, 0
    for n in _PSCALARS:
        d[n] = P[i]
        i += 1
    for name, n in _PARRAYS:
        d[name] = [P[i + k] for k in range(n)]
        i += n
    return d


# ---- state vector x ------------------------------------------------------------------------
def idx_angle(k):          # k: 0 hub_m, 1 hub_c, 2.. throws
    return k


def idx_speed(k):
    return N_CHAIN + k


_JB = 2 * N_CHAIN


def idx_journal(j):        # (x, y, vx, vy) of journal j (j = N_JOURNALS: the FE shaft's 5th journal;
    #                        fe: in the body's spinning frame)
    if j == N_JOURNALS:
        return _J5, _J5 + 1, _J5 + 2, _J5 + 3
    return _JB + 2 * j, _JB + 2 * j + 1, _JB + 2 * N_JOURNALS + 2 * j, _JB + 2 * N_JOURNALS + 2 * j + 1


_CB = _JB + 4 * N_JOURNALS


def idx_clear(i):          # (psi, s, psi_dot, s_dot, hdot_impact) of throw i
    return _CB + 2 * i, _CB + 2 * i + 1, _CB + 2 * N_THROWS + 2 * i, _CB + 2 * N_THROWS + 2 * i + 1, \
        _CB + 4 * N_THROWS + i


_MB = _CB + 5 * N_THROWS


def idx_mode(m):           # (η, η̇) of fixed-interface mode m of the reduced shaft
    return _MB + m, _MB + N_MODES + m


_J5 = _MB + 2 * N_MODES
_BX = _J5 + 4


def idx_body(k):           # (coordinate, rate) k of the FE body beyond its journals: pins, modes
    return _BX + k, _BX + N_BODY_EXTRA + k


IDX_TAU = _BX + 2 * N_BODY_EXTRA
NX = IDX_TAU + 1

# ---- u ↔ x: the references the stepper stores in u -----------------------------------------
_REF_U = np.arange(2 + N_THROWS + len(BEARING_PORTS) * N_JOURNALS, _U_SLOPE)
_REF_X = np.array([i for j in range(N_JOURNALS) for i in idx_journal(j)] + [idx_angle(1), idx_speed(1)])
_U_FRAME = _U_SLOPE - 2      # u: the frame's reference angle, then speed
_FILM = slice(2 + N_THROWS, 2 + N_THROWS + len(BEARING_PORTS) * N_JOURNALS)
# the film's K and C entries of u (the substep count depends on them, not on Fx, Fy)
_FILM_KC = np.array([2 + N_THROWS + len(BEARING_PORTS) * j + k
                     for j in range(N_JOURNALS) for k in range(2, len(BEARING_PORTS))])

# ---- outputs y -----------------------------------------------------------------------------
THROW_OUTPUTS = ("theta", "x", "v", "a", "x_err", "v_err", "a_err", "F_contact", "pen", "F_friction",
                 "contact")
JOURNAL_OUTPUTS = ("xj", "yj", "vxj", "vyj", "omegaj", "rub", "M_rub")
#: fillet stresses of the FE body (worse face of each journal and pin fillet; 0 when lumped)
FILLET_OUTPUTS = (("sigma_jf", N_FE_JOURNALS), ("tau_jf", N_FE_JOURNALS), ("sigma_pf", N_THROWS), ("tau_pf", N_THROWS))
OUTPUT_NAMES = (["T_motor_end", "T_crank_end"]
                + [f"{q}_{i + 1}" for q in THROW_OUTPUTS for i in range(N_THROWS)]
                + [f"{q}_{j + 1}" for q in JOURNAL_OUTPUTS for j in range(N_JOURNALS)]
                + [f"{q}_{k + 1}" for q, n in FILLET_OUTPUTS for k in range(n)]
                + ["energy", "max_pen_ratio"])
_OUT_X = np.array([OUTPUT_NAMES.index(f"x_{i + 1}") for i in range(N_THROWS)])
