"""Sizes and vector layouts of the crank-train stepper: the input vector u, the state x,
the outputs y and the parameter vector p (what the generated code takes at run time).

The sizes are data: a :class:`Layout` (throws, journals, FE journals) gives every count
and index; :data:`DEFAULT_LAYOUT` is the default four-throw machine. The module-level
names below are the default layout's, kept for the default build and its callers."""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

#: most throws of one machine (one double-acting cylinder per throw)
MAX_THROWS = 10
BEARING_PORTS = ("Fx", "Fy", "Kxx", "Kxy", "Kyx", "Kyy", "Cxx", "Cxy", "Cyx", "Cyy")
N_MODES = 6               # fixed-interface modes of the reduced shaft (states; inert when lumped)
N_BODY_MODES = 12         # fixed-interface modes of the spinning FE body

THROW_OUTPUTS = ("theta", "x", "v", "a", "x_err", "v_err", "a_err", "F_contact", "pen", "F_friction",
                 "contact")
JOURNAL_OUTPUTS = ("xj", "yj", "vxj", "vyj", "omegaj", "rub", "M_rub")

_PSCALARS = ["r", "l", "J_hub_motor", "J_hub_crank", "k_motor_shaft", "c_motor_shaft", "k_coupling",
             "c_coupling", "g", "R_pin", "L_pin", "C_max", "h_max",
             "mu_s", "mu_d", "v_s", "v_d", "K_rub", "C_rub", "mu_rub", "E_eff", "film"]


class Unpacked(dict):
    """The parameter vector by name (:meth:`Layout.unpack`), with the layout it was
    packed for (``.layout``): the equations read their sizes from it."""

    def __init__(self, layout: Layout, entries: dict):
        super().__init__(entries)
        self.layout = layout


@dataclass(frozen=True)
class Layout:
    """Sizes of one crank train and the layouts of its vectors.

    Parameters
    ----------
    n_throws : int
        Slider-crank throws, 1 … :data:`MAX_THROWS`.
    n_journals : int
        Main journals of the lumped shaft (bearing ports): one per throw, each carrying
        that throw's whole load, so n_journals = n_throws.
    n_fe_journals : int
        Main journals of the FE shaft (the spinning body's; its last one on the last
        bearing's film). Only the default geometry (:data:`FE_LAYOUT`) has an FE body;
        for other layouts the FE states are slots the lumped model leaves at rest.
    """

    n_throws: int = 4
    n_journals: int = 4
    n_fe_journals: int = 5

    def __post_init__(self):
        if not 1 <= self.n_throws <= MAX_THROWS:
            raise ValueError(f"n_throws = {self.n_throws}: must be in 1 … {MAX_THROWS}")
        if self.n_journals != self.n_throws:
            raise ValueError(f"n_journals = {self.n_journals}: the lumped journals carry one throw each, "
                             f"so there are n_throws = {self.n_throws}")
        if self.n_fe_journals < self.n_journals:
            raise ValueError(f"n_fe_journals = {self.n_fe_journals}: at least n_journals = {self.n_journals}")

    @classmethod
    def for_throws(cls, n: int) -> Layout:
        """The layout of an n-throw machine: n journals, n + 1 FE journals (4 → the default)."""
        return cls(n, n, n + 1)

    @property
    def has_fe(self) -> bool:
        """The spinning FE body (``shaft_model = "fe"``) exists for this layout: the
        default geometry's only."""
        return self == FE_LAYOUT

    # ---- sizes -----------------------------------------------------------------------------
    @property
    def N_CHAIN(self) -> int:          # hub_m, hub_c, throws
        return 2 + self.n_throws

    @property
    def N_SHAFT(self) -> int:          # physical DOFs of the shaft block: hub_c, throws
        return 1 + self.n_throws

    @property
    def N_LAT(self) -> int:            # the FE body's journal coordinates (x, y per journal, body frame)
        return 2 * self.n_fe_journals

    @property
    def N_BODY_EXTRA(self) -> int:     # the FE body's pin coordinates and modes (states beyond the journals')
        return 2 * self.n_throws + N_BODY_MODES

    # ---- input vector u --------------------------------------------------------------------
    # u layout: φ_m, ω_m, F_gas (n_throws), bearing ports (n_journals × 10), journal reference
    # states (n_journals × 4), the frame's reference angle and speed (hub_c: the FE body's
    # journal states are in its spinning frame), gas-force slopes dF/dx (n_throws), piston
    # reference positions x_k (n_throws, the gas FMU's x input)
    @property
    def N_FILM_U(self) -> int:         # φ_m, ω_m, F_gas, the bearing ports: the FMU's inputs before dFdx
        return 2 + self.n_throws + len(BEARING_PORTS) * self.n_journals

    @property
    def U_SLOPE(self) -> int:
        return self.N_FILM_U + 4 * self.n_journals + 2

    @property
    def U_XREF(self) -> int:
        return self.U_SLOPE + self.n_throws

    @property
    def U_FRAME(self) -> int:          # u: the frame's reference angle, then speed
        return self.U_SLOPE - 2

    @property
    def NU(self) -> int:
        return self.U_XREF + self.n_throws

    def u_index(self) -> list[str]:
        """Names of the entries of the input vector u (order of the stepper)."""
        names = ["phi_motor", "omega_motor"] + [f"F_gas_{i + 1}" for i in range(self.n_throws)]
        for j in range(self.n_journals):
            names += [f"{p}_{j + 1}" for p in BEARING_PORTS]
        for j in range(self.n_journals):
            names += [f"{p}_ref_{j + 1}" for p in ("x", "y", "vx", "vy")]
        names += ["phi_ref_frame", "omega_ref_frame"]
        names += [f"dFdx_{i + 1}" for i in range(self.n_throws)]
        names += [f"xp_ref_{i + 1}" for i in range(self.n_throws)]
        return names

    # ---- parameter vector p ----------------------------------------------------------------
    @cached_property
    def PARRAYS(self) -> list[tuple[str, int]]:
        nt, nj, ns, nl = self.n_throws, self.n_journals, self.N_SHAFT, self.N_LAT
        return [("m_rec", nt), ("m_rot", nt), ("crank_phase", nt), ("cyl_angle", nt),
                ("c_abs", nt), ("m_journal", nj), ("c_bearing", nj),
                ("clearance", nt), ("model", nt), ("restitution", nt), ("m_small_end", nt), ("K_ln", nt),
                ("shaft_S", ns ** 2), ("shaft_Mbm", ns * N_MODES), ("shaft_K", ns ** 2),
                ("shaft_C", ns ** 2), ("shaft_w2", N_MODES), ("shaft_cm", N_MODES),
                ("body_on", 1), ("body_beta", 1), ("body_flex", nl ** 2), ("body_mu", 3)]

    @property
    def NP(self) -> int:
        return len(_PSCALARS) + sum(n for _, n in self.PARRAYS)

    def param_index(self, name: str, k: int = 0) -> int:
        """Position of entry k of parameter ``name`` in the parameter vector."""
        if name in _PSCALARS:
            return _PSCALARS.index(name)
        i = len(_PSCALARS)
        for n, size in self.PARRAYS:
            if n == name:
                return i + k
            i += size
        raise KeyError(name)

    @property
    def P_LATERAL(self) -> int:
        """The parameter that selects the compiled stepper's variant: 1 ⇔ fe (the spinning FE body)."""
        return self.param_index("body_on")

    def unpack(self, P) -> Unpacked:
        """The parameter vector P (numbers or CasADi symbols) by name: scalars as entries,
        arrays as lists of entries (the matrices row-major)."""
        d, i = {}, 0
        for n in _PSCALARS:
            d[n] = P[i]
            i += 1
        for name, n in self.PARRAYS:
            d[name] = [P[i + k] for k in range(n)]
            i += n
        return Unpacked(self, d)

    # ---- state vector x --------------------------------------------------------------------
    def idx_angle(self, k):          # k: 0 hub_m, 1 hub_c, 2.. throws
        return k

    def idx_speed(self, k):
        return self.N_CHAIN + k

    @property
    def JB(self) -> int:
        return 2 * self.N_CHAIN

    def idx_journal(self, j):
        """(x, y, vx, vy) of journal j (j = n_journals: the FE shaft's extra journal;
        fe: in the body's spinning frame)."""
        if j == self.n_journals:
            return self.J5, self.J5 + 1, self.J5 + 2, self.J5 + 3
        jb, nj = self.JB, self.n_journals
        return jb + 2 * j, jb + 2 * j + 1, jb + 2 * nj + 2 * j, jb + 2 * nj + 2 * j + 1

    @property
    def CB(self) -> int:
        return self.JB + 4 * self.n_journals

    def idx_clear(self, i):
        """(psi, s, psi_dot, s_dot, hdot_impact) of throw i."""
        cb, nt = self.CB, self.n_throws
        return cb + 2 * i, cb + 2 * i + 1, cb + 2 * nt + 2 * i, cb + 2 * nt + 2 * i + 1, cb + 4 * nt + i

    @property
    def MB(self) -> int:
        return self.CB + 5 * self.n_throws

    def idx_mode(self, m):           # (η, η̇) of fixed-interface mode m of the reduced shaft
        return self.MB + m, self.MB + N_MODES + m

    @property
    def J5(self) -> int:
        return self.MB + 2 * N_MODES

    @property
    def BX(self) -> int:
        return self.J5 + 4

    def idx_body(self, k):           # (coordinate, rate) k of the FE body beyond its journals: pins, modes
        return self.BX + k, self.BX + self.N_BODY_EXTRA + k

    @property
    def IDX_TAU(self) -> int:
        return self.BX + 2 * self.N_BODY_EXTRA

    @property
    def NX(self) -> int:
        return self.IDX_TAU + 1

    # ---- u ↔ x: the references the stepper stores in u -------------------------------------
    @cached_property
    def REF_U(self) -> np.ndarray:
        return np.arange(self.N_FILM_U, self.U_SLOPE)

    @cached_property
    def REF_X(self) -> np.ndarray:
        return np.array([i for j in range(self.n_journals) for i in self.idx_journal(j)]
                        + [self.idx_angle(1), self.idx_speed(1)])

    @property
    def FILM(self) -> slice:
        return slice(2 + self.n_throws, self.N_FILM_U)

    @cached_property
    def FILM_KC(self) -> np.ndarray:
        """The film's K and C entries of u (the substep count depends on them, not on Fx, Fy)."""
        nb = len(BEARING_PORTS)
        return np.array([2 + self.n_throws + nb * j + k for j in range(self.n_journals) for k in range(2, nb)])

    # ---- outputs y -------------------------------------------------------------------------
    @property
    def FILLET_OUTPUTS(self) -> tuple:
        """Fillet stresses of the FE body (worse face of each journal and pin fillet; 0
        when lumped); none for a layout without an FE body."""
        if not self.has_fe:
            return ()
        return (("sigma_jf", self.n_fe_journals), ("tau_jf", self.n_fe_journals), ("sigma_pf", self.n_throws),
                ("tau_pf", self.n_throws))

    @cached_property
    def OUTPUT_NAMES(self) -> list[str]:
        return (["T_motor_end", "T_crank_end"]
                + [f"{q}_{i + 1}" for q in THROW_OUTPUTS for i in range(self.n_throws)]
                + [f"{q}_{j + 1}" for q in JOURNAL_OUTPUTS for j in range(self.n_journals)]
                + [f"{q}_{k + 1}" for q, n in self.FILLET_OUTPUTS for k in range(n)]
                + ["energy", "max_pen_ratio"])

    @cached_property
    def OUT_X(self) -> np.ndarray:
        return np.array([self.OUTPUT_NAMES.index(f"x_{i + 1}") for i in range(self.n_throws)])


#: the default machine: four throws on four journals, the FE shaft's five
DEFAULT_LAYOUT = Layout(4, 4, 5)
#: the one layout with a spinning FE body (the default crankshaft geometry: 4 pins, 5 journals)
FE_LAYOUT = DEFAULT_LAYOUT

# ---- the default layout's names (the default build and its callers) -------------------------
_D = DEFAULT_LAYOUT
N_THROWS, N_JOURNALS, N_FE_JOURNALS = _D.n_throws, _D.n_journals, _D.n_fe_journals
N_CHAIN, N_SHAFT, N_LAT, N_BODY_EXTRA = _D.N_CHAIN, _D.N_SHAFT, _D.N_LAT, _D.N_BODY_EXTRA
NU, NP, NX, IDX_TAU = _D.NU, _D.NP, _D.NX, _D.IDX_TAU
_U_SLOPE, _U_XREF, _U_FRAME = _D.U_SLOPE, _D.U_XREF, _D.U_FRAME
_PARRAYS = _D.PARRAYS
P_LATERAL = _D.P_LATERAL
_JB, _CB, _MB, _J5, _BX = _D.JB, _D.CB, _D.MB, _D.J5, _D.BX
_REF_U, _REF_X, _FILM, _FILM_KC = _D.REF_U, _D.REF_X, _D.FILM, _D.FILM_KC
FILLET_OUTPUTS = _D.FILLET_OUTPUTS
OUTPUT_NAMES = _D.OUTPUT_NAMES
_OUT_X = _D.OUT_X
u_index, param_index, _unpack = _D.u_index, _D.param_index, _D.unpack
idx_angle, idx_speed, idx_journal, idx_clear, idx_mode, idx_body = (
    _D.idx_angle, _D.idx_speed, _D.idx_journal, _D.idx_clear, _D.idx_mode, _D.idx_body)
