"""The crank train's parameters (:class:`CrankTrainParams`, the reconstructed default
machine) and the rules on them (:func:`parameter_rules`, shared with the native FMU)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from types import SimpleNamespace

import numpy as np

from .. import crankshaft_fe, pin_contact as pc
from .layout import DEFAULT_LAYOUT, Layout

JOURNAL_SUPPORTS = ("film", "rigid")
SHAFT_MODELS = ("lumped", "fe")
#: the FE body's substep on films (:mod:`.imex`): the cheaper by the substep rule, or one of them
FE_STEPPERS = ("auto", "rk4", "imex")


#: why shaft_model = fe is refused for a layout other than the default geometry's
FE_ONLY_DEFAULT = ("shaft_model = fe: the FE crankshaft exists for the default geometry only (4 throws, "
                   "5 FE journals); this machine has the lumped shaft")


def _four(v):
    return field(default_factory=lambda: tuple([v] * 4))


@dataclass
class CrankTrainParams:
    """The paper's compressor (reconstructed); every value's source in data/machines/paper-4throw.toml."""

    r: float = 0.04445               # m, crank radius: stroke 88.9 mm (3.5 in)
    l: float = 0.210                 # m, conrod length: r/l = 0.212 → v ±7.07 m/s, a_max +1304 m/s²
    m_rec: tuple = _four(30.0)       # kg, piston + rod + crosshead + 1/3 conrod
    m_rot: tuple = _four(10.0)       # kg, 2/3 conrod at the crank pin
    J_throw: tuple = _four(0.35)     # kg·m², webs + pin + counterweights of one throw
    crank_phase_deg: tuple = (0.0, 180.0, 90.0, 270.0)     # balanced opposed 4-throw
    cylinder_angle_deg: tuple = (0.0, 180.0, 0.0, 180.0)   # cylinder axes ±x
    J_hub_motor: float = 0.4         # kg·m², coupling hub on the motor shaft
    J_hub_crank: float = 4.0         # kg·m², coupling hub + flywheel on the crankshaft (ζ near the paper)
    k_motor_shaft: float = 3.0e6     # N·m/rad, motor shaft rotor → hub (d ≈ 120 mm, 0.5 m)
    c_motor_shaft: float = 60.0      # N·m·s/rad
    k_coupling: float = 9.75e5       # N·m/rad, elastic coupling: modes 55.4, 135.1, 329.7 Hz, ≥ 9 % from orders 1–10
    c_coupling: float = 150.0        # N·m·s/rad
    k_crank_input: float = 2.0e6     # N·m/rad, crankshaft input end hub → throw 1
    c_crank_input: float = 40.0      # N·m·s/rad
    k_crank: tuple = (1.5e6, 1.5e6, 1.5e6)   # N·m/rad, journal sections between throws
    c_crank: tuple = (30.0, 30.0, 30.0)      # N·m·s/rad
    c_abs: tuple = _four(0.12)       # N·m·s/rad, throw-to-ground drag: 4·c·ω² ≈ 11.6 kW (≈ 5 % mech. loss)
    m_journal: tuple = _four(40.0)   # kg, crankshaft mass carried by each main journal
    c_bearing: tuple = _four(0.10e-3)  # m, radial clearance of the main bearings (rub limit)
    g: float = 9.81                  # m/s²
    omega0: float = 1486.0 * math.pi / 30.0   # rad/s, initial speed
    T_initial: float = 0.0           # N·m, torque pre-twisting the chain at t = 0
    max_substep: float = 5e-5        # s, accuracy bound on the RK4 substep
    journal_support: str = "film"    # film: journals on the bearing inputs; rigid: held centred
    shaft_model: str = "lumped"      # lumped: J_throw/k_crank chain; fe: the spinning FE body
    fe_stepper: str = "auto"         # fe on films: auto | rk4 | imex (the films' damping implicit)
    # ---- crosshead-pin clearance joints (paper §2.1) ----
    clearance: tuple = _four(0.0)    # m, radial pin clearance per throw; 0 ⇒ ideal joint
    contact_model: tuple = _four("ln")   # ln | efm | hybrid per throw
    restitution: tuple = _four(0.9)  # coefficient of restitution e_r ∈ (0, 1]
    m_small_end: tuple = _four(5.0)  # kg, conrod small-end share of m_rec (moves with the bushing)
    R_pin: float = 0.035             # m, crosshead pin radius (70 mm pin)
    L_pin: float = 0.080             # m, bushing (contact) length
    E_pin: float = 2.07e11           # Pa, steel pin
    nu_pin: float = 0.29
    E_bush: float = 1.10e11          # Pa, bronze bushing
    nu_bush: float = 0.34
    C_max: float = 1.0e5             # N·s/m, hybrid: full step damping (ADAMS IMPACT cmax)
    h_max: float = 1.0e-5            # m, hybrid: penetration of full damping (ADAMS dmax)
    mu_s: float = 0.10               # static friction coefficient (lubricated bronze/steel)
    mu_d: float = 0.08               # dynamic friction coefficient
    v_s: float = 1.0e-3              # m/s, stiction velocity limit
    v_d: float = 1.0e-2              # m/s, full dynamic friction from this sliding speed
    blowup_factor: float = 10.0      # penetration beyond this multiple of the clearance = blow-up
    # ---- main-journal rub-impact ----
    K_rub: float = 2.0e9             # N/m, rub contact stiffness
    C_rub: float = 2.0e4             # N·s/m, rub contact damping
    mu_rub: float = 0.15             # rub friction coefficient

    @classmethod
    def for_throws(cls, n: int, **overrides) -> CrankTrainParams:
        """An n-throw machine: the default machine's per-throw values repeated, the crank
        phases evenly spread (360/n apart), every cylinder axis at 0, n − 1 shaft sections
        of the default's stiffness and damping; ``overrides`` on top (n = 4 is not the
        default machine: its phases are the balanced opposed 0, 180, 90, 270 deg)."""
        d = cls()
        per_throw = {f: tuple([getattr(d, f)[0]] * n) for f in _PER_THROW + _PER_JOURNAL}
        per_throw.update(k_crank=tuple([d.k_crank[0]] * (n - 1)), c_crank=tuple([d.c_crank[0]] * (n - 1)),
                         crank_phase_deg=tuple(360.0 * i / n for i in range(n)),
                         cylinder_angle_deg=tuple([0.0] * n))
        return cls(**{**per_throw, **overrides})

    @property
    def layout(self) -> Layout:
        """The sizes, from the lengths of the tuples (:meth:`Layout.for_throws`: 4 throws
        give :data:`~.layout.DEFAULT_LAYOUT`). ValueError for tuples of mixed lengths."""
        n = len(self.m_rec)
        bad = [f for f in _PER_THROW if len(getattr(self, f)) != n]
        bad += [f for f in ("k_crank", "c_crank") if len(getattr(self, f)) != n - 1]
        if bad:
            raise ValueError(f"{', '.join(bad)}: not sized for {n} throws (len(m_rec); k_crank, c_crank: n - 1)")
        if len(self.m_journal) != n or len(self.c_bearing) != n:
            return Layout(n, len(self.m_journal), n + 1)       # its ValueError names the journals
        return DEFAULT_LAYOUT if n == DEFAULT_LAYOUT.n_throws else Layout.for_throws(n)

    def check(self) -> list[tuple[str, str]]:
        """``[(parameter, problem), ...]``, empty when the parameters are valid."""
        try:
            n_throws = self.layout.n_throws
        except ValueError as e:
            return [("m_rec", str(e))]
        bad = []
        for i in range(n_throws):
            if self.contact_model[i] not in pc.MODELS:
                bad.append((f"contact_model_{i + 1}", f"allowed: {', '.join(pc.MODELS)}"))
        if self.journal_support not in JOURNAL_SUPPORTS:
            bad.append(("journal_support", f"allowed: {', '.join(JOURNAL_SUPPORTS)}"))
        if self.shaft_model not in SHAFT_MODELS:
            bad.append(("shaft_model", f"allowed: {', '.join(SHAFT_MODELS)}"))
        if self.fe_stepper not in FE_STEPPERS:
            bad.append(("fe_stepper", f"allowed: {', '.join(FE_STEPPERS)}"))
        fe = self.shaft_model == "fe"
        return [(name, problem) for violated, name, problem in parameter_rules(self, fe) if violated] + bad

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


#: the tuples of one entry per throw, and per journal
_PER_THROW = ("m_rec", "m_rot", "J_throw", "crank_phase_deg", "cylinder_angle_deg", "c_abs", "clearance",
              "contact_model", "restitution", "m_small_end")
_PER_JOURNAL = ("m_journal", "c_bearing")


def parameter_rules(p, fe, ops=None) -> list[tuple]:
    """``(violated, parameter, problem)`` of every rule on the numeric parameters ``p``
    (CrankTrainParams' attributes: floats, or CasADi symbols with ``ops = casadi``; its
    ``layout`` the sizes); ``fe``: shaft_model is fe, refused for a layout without the FE
    body. The native FMU reports the first violated rule."""
    ops = ops or MATH_OPS
    rules = [(ops.logic_not(getattr(p, n) > 0), n, "must be > 0")
             for n in ("r", "l", "J_hub_motor", "J_hub_crank", "k_motor_shaft", "k_coupling", "k_crank_input",
                       "max_substep", "R_pin", "L_pin", "E_pin", "E_bush", "h_max", "v_s", "blowup_factor",
                       "K_rub")]
    rules.append((p.l <= p.r, "l", "conrod must be longer than the crank radius"))
    rules += [(getattr(p, n) < 0, n, "must be >= 0")
              for n in ("c_motor_shaft", "c_coupling", "c_crank_input", "g", "C_max", "mu_s", "mu_d",
                        "C_rub", "mu_rub")]
    rules.append((p.v_d <= p.v_s, "v_d", "must be > v_s"))
    rules.append((p.mu_d > p.mu_s, "mu_d", "dynamic friction must not exceed static friction mu_s"))
    rules += [(ops.logic_not(ops.logic_and(0 <= getattr(p, n), getattr(p, n) < 0.5)), n,
               "Poisson ratio must be in [0, 0.5)") for n in ("nu_pin", "nu_bush")]
    for n, lo in (("m_rec", 0.0), ("m_rot", 0.0), ("J_throw", 1e-300), ("k_crank", 1e-300),
                  ("c_crank", 0.0), ("c_abs", 0.0), ("m_journal", 1e-300), ("c_bearing", 1e-300),
                  ("clearance", 0.0)):
        rules += [(ops.logic_not(v >= lo), f"{n}_{i + 1}", "must be > 0" if lo > 0 else "must be >= 0")
                  for i, v in enumerate(getattr(p, n))]
    for i in range(len(p.m_rec)):
        e_r, m_se = p.restitution[i], p.m_small_end[i]
        rules.append((ops.logic_not(ops.logic_and(0.0 < e_r, e_r <= 1.0)), f"restitution_{i + 1}",
                      "must be in (0, 1]"))
        rules.append((ops.logic_and(p.clearance[i] > 0, ops.logic_not(ops.logic_and(0.0 < m_se, m_se < p.m_rec[i]))),
                      f"m_small_end_{i + 1}", "must be in (0, m_rec) for a clearance joint"))
    if not p.layout.has_fe:           # no FE body for this layout: fe refused
        return rules + [(fe, "shaft_model", FE_ONLY_DEFAULT)]
    r_fe, phases = fe_shaft_geometry()
    rules.append((ops.logic_and(fe, ops.fabs(p.r - r_fe) > 1e-9), "r",
                  f"shaft_model = fe: must be the reduced shaft's crank radius {r_fe:g} m"))
    for i in range(len(phases)):
        off = ops.fmod(p.crank_phase_deg[i] - phases[i] + 180.0, 360.0)    # Python's %: sign of 360
        off = ops.if_else(off < 0, off + 360.0, off) - 180.0
        rules.append((ops.logic_and(fe, ops.fabs(off) > 1e-6), f"crank_phase_deg_{i + 1}",
                      f"shaft_model = fe: must be the reduced shaft's pin angle {phases[i]:g} deg"))
    return rules


def fe_shaft_geometry():
    """(crank radius [m], pin angles [deg]) of the default FE crankshaft."""
    g = crankshaft_fe.CrankshaftGeometry.default()
    return g.r, tuple(t.angle_deg for t in g.throws)


#: math backend of the ops-generic functions (:func:`parameter_rules`,
#: :func:`~.stepper.contact_lambda`, :func:`~.stepper.initial_state`) for plain floats
#: (``casadi`` serves the native FMU with the same expressions)
MATH_OPS = SimpleNamespace(sin=math.sin, cos=math.cos, sqrt=math.sqrt, asin=math.asin, exp=math.exp,
                           fmax=max, fabs=abs, fmod=math.fmod, if_else=lambda c, a, b: a if c else b,
                           logic_and=lambda a, b: a and b, logic_not=lambda a: not a,
                           solve=np.linalg.solve, vector=lambda v: np.array(v, dtype=float))
