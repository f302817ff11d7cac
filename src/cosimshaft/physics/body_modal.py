r"""Modal analysis of the train on the spinning FE body: the linearisation, at a running
speed Ω, of the same coupled body the crank train's ``fe`` variant integrates
(:mod:`.spinning_body`, the coupling seat's rotation θ as the frame), averaged over one
revolution.

What is linearised
------------------
Coordinates z = (θ, q, hub_m[, rotor][, one crosshead per throw with pin contact]) about
the undeflected state turning at Ω (q = 0; the body's centrifugal deflection and the
running loads are left out: they change the mass matrix at second order):

* the body's kinetic energy ½θ̇²J(q) + θ̇b(q)ᵀq̇ + ½q̇ᵀMq̇ with every throw's masses added as
  point masses at its pin (mass tensor M_t in the body frame, see below): mass
  [[J0 + J_hub_crank, sᵀ], [s, M]]; gyroscopic terms 2Ωaᵀq̇ on θ, −2Ωa·δθ̇ and Ω(G − Gᵀ)q̇
  on q; centrifugal softening −Ω²M_c on q; stiffness K, damping βK (the stepper's β);
* the drive line as in the stepper: J_hub_crank on θ, the coupling to hub_m
  (J_hub_motor), the motor shaft to the held rotor (prescribed speed) or to a free one;
* a throw: the rotating conrod mass m_rot (M_t = m_rot·I) and the reciprocating mass by
  its mean over a revolution, M_t = m_rec·⟨g_b g_bᵀ⟩ with g_b the direction ∂s/∂P of the
  slider-crank seen from the body frame (:func:`reciprocating_mean`: diagonal in the pin's
  radial/tangential axes; its tangential part m_rec⟨x'²⟩/r² is the classic "mean
  reciprocating inertia"). With pin contact the tangential part is a crosshead of mass
  m_rec tied to the pin's tangential motion r·δθ + e_t·u_pin by the linearised contact
  spring, lever √⟨x'²⟩/r (k → ∞ gives back the ideal pin); the radial part stays on the pin;
* throw drag c_abs on each pin's spin θ̇ + u̇_rz(pin), as in the stepper;
* journals held (rigid) or on films: the bearing-frame K, C of
  :attr:`modal.TrainSpec.coefficients` at the bearing's static load and Ω, turned into the
  body frame and averaged over the revolution, ⟨RᵀKR⟩ and ⟨RᵀCR⟩ (the isotropic part
  and the skew part: exact for an isotropic film), with the transport term of the
  body-frame velocity, Ẋ = R(u̇ + ΩĴu): stiffness ⟨RᵀKR⟩ + Ω⟨RᵀCR⟩Ĵ.

The frequencies are those of the body frame, where the crankshaft is time-invariant.
Torsional modes are the same in any frame; a lateral whirl seen from the bearing frame is
shifted by ±Ω. What the averaging drops: the 2Ω parametric terms of anisotropic films and
the 1Ω…nΩ ones of the reciprocating masses (a Floquet analysis would keep them).

The result is a :class:`modal.Train`, so :func:`modal.undamped_modes`,
:func:`modal.damped_modes` and :func:`modal.campbell_sweep` serve it unchanged; the
undamped problem keeps the film direct terms and the centrifugal softening, the damped one
adds the gyroscopic and cross-coupled terms.
"""
from __future__ import annotations

import math

import numpy as np

from . import crankshaft_fe as fe
from . import spinning_body as sb
from .crank_train.matrices import _fe_damping_ratio
from .modal import CASES, Bearing, ModalError, PinContact, Train, TrainSpec

#: fixed-interface modes of the modal body: more than the stepper's 12 — the 10th mode on
#: rigid journals is 2.7 % off with 12, 0.3 % with 36 (tests/test_body_modal)
N_MODAL_MODES = 36
_QUARTER = np.array([[0.0, -1.0], [1.0, 0.0]])
_N_AVERAGE = 720


def reciprocating_mean(r: float, l: float) -> tuple[float, float]:
    """⟨g_b g_bᵀ⟩ of the ideal slider-crank in the pin's radial and tangential axes.

    Parameters
    ----------
    r, l : float
        Crank radius and conrod length [m].

    Returns
    -------
    (float, float)
        The radial and tangential entries [-] (the off-diagonal ones vanish by the
        symmetry of a revolution); the tangential one is ⟨x'²⟩/r².
    """
    phi = np.linspace(0.0, 2 * np.pi, _N_AVERAGE + 1)[:-1]
    eps = -r * np.sin(phi) / np.sqrt(l ** 2 - (r * np.sin(phi)) ** 2)     # g = (1, ε), cylinder axes
    g_rad = np.cos(phi) + eps * np.sin(phi)                              # g onto the pin's radius
    g_tan = -np.sin(phi) + eps * np.cos(phi)
    return float(np.mean(g_rad ** 2)), float(np.mean(g_tan ** 2))


def frame_average(A) -> np.ndarray:
    """⟨R(θ)ᵀ A R(θ)⟩ over a revolution of a 2×2 bearing-frame matrix: its isotropic and
    skew parts, (tr A/2)·I + ((A₂₁ − A₁₂)/2)·Ĵ."""
    A = np.asarray(A, float)
    return 0.5 * (A[0, 0] + A[1, 1]) * np.eye(2) + 0.5 * (A[1, 0] - A[0, 1]) * _QUARTER


class _Terms:
    """The body's inertia terms over q (J0, s, a, Mc, G, M) with point masses added."""

    def __init__(self, body: sb.SpinningBody):
        self.J0, self.s, self.a = body.J0, body.s.copy(), body.a.copy()
        self.Mc, self.G, self.M = body.Mc.copy(), body.G.copy(), body.M.copy()

    def add_point_mass(self, k, x0, Mt):
        """A mass tensor Mt (2×2, body frame) at body coordinates k = (ix, iy) whose point
        sits at x0 (body frame): ½(θ̇Ĵ(x0 + u) + u̇)ᵀMt(θ̇Ĵ(x0 + u) + u̇)."""
        N = _QUARTER.T @ Mt @ _QUARTER
        ix = np.ix_(k, k)
        self.J0 += float(x0 @ N @ x0)
        self.a[list(k)] += N @ x0
        self.Mc[ix] += N
        self.s[list(k)] += Mt @ _QUARTER @ x0
        self.G[ix] += Mt @ _QUARTER
        self.M[ix] += Mt


class BodyTrainBuilder:
    """Reduces the spinning body once; :meth:`train` linearises a case at a speed.

    Parameters
    ----------
    spec : modal.TrainSpec, optional
        Crank parameters, geometry, bearings, film coefficient source, pin contact and
        motor (``n_modes_cb``, ``hub_radius`` and the prestress fields are not used).
        None: ``TrainSpec()``.
    n_modes : int
        Fixed-interface modes of the body (default :data:`N_MODAL_MODES`).
    body : spinning_body.SpinningBody, optional
        A body to reuse (it should be that of ``spec.geometry``; not checked).

    Raises
    ------
    ModalError
        The body's throws and the crank parameters disagree, or the number of bearings
        is neither 0, 1 nor one per journal.
    """

    def __init__(self, spec: TrainSpec | None = None, n_modes: int = N_MODAL_MODES,
                 body: sb.SpinningBody | None = None):
        self.spec = spec or TrainSpec()
        self.body = body or sb.build(self.spec.geometry, n_modes)
        self.pins = sorted(self.body.pin_x0)
        self.journals = sorted({c.split(".")[0] for c in self.body.coords if c.startswith("journal_")})
        p = self.spec.crank
        if len(self.pins) != len(p.m_rec):
            raise ModalError(f"crankshaft has {len(self.pins)} throws, crank parameters {len(p.m_rec)}")
        if len(self.spec.bearings) not in (0, 1, len(self.journals)):
            raise ModalError(f"{len(self.spec.bearings)} bearings for {len(self.journals)} main journals: "
                             "give one per journal or a single one for all")
        T = self.body.T
        self.parts_q = {c: T.T @ self.body.model.K_parts[c] @ T for c in fe.CATEGORIES}

    def bearing(self, j: int) -> Bearing:
        """The bearing of main journal j (0-based), as :meth:`modal.TrainBuilder.bearing`."""
        b = self.spec.bearings
        return Bearing() if not b else (b[0] if len(b) == 1 else b[j])

    def dofs(self, contact: bool) -> list:
        """Names of z: ``frame.rz``, the body's coordinates, ``hub_motor.rz``, ``rotor.rz``
        (free rotor), ``crosshead_k`` (pin contact)."""
        out = ["frame.rz"] + list(self.body.coords) + ["hub_motor.rz"]
        out += ["rotor.rz"] if self.spec.motor_inertia is not None else []
        return out + ([f"crosshead_{k + 1}" for k in range(len(self.pins))] if contact else [])

    def train(self, case: str = "SBC", rpm: float = 1486.0) -> Train:
        """The linearised train of one case at one speed (module doc).

        Parameters
        ----------
        case : str
            ``"CPC"``, ``"SBC"``, ``"MC"`` or ``"rigid"`` (:data:`modal.CASES`).
        rpm : float
            Running speed [rpm] (≥ 0): the frame's spin and the films' speed.

        Returns
        -------
        modal.Train
            M, K_sym (film direct terms, centrifugal softening), K (with the film
            cross-coupling and transport), C (damping and the gyroscopic terms) and the
            energy parts over z without the held DOFs.

        Raises
        ------
        ModalError
            Unknown ``case``, a negative speed, or non-finite film coefficients.
        """
        a, dofs, held, _ = self._assemble(case, rpm)
        keep = np.setdiff1d(np.arange(len(dofs)), held)
        sub = np.ix_(keep, keep)
        return Train(a.M[sub], a.Ks[sub], (a.Ks + a.Kx)[sub], a.C[sub], {c: v[sub] for c, v in a.parts.items()},
                     [dofs[k] for k in keep], case, rpm)

    def running_deflection(self, case: str = "SBC", rpm: float = 1486.0) -> dict:
        """The body's centrifugal deflection q0 the train is linearised about.

        Parameters
        ----------
        case, rpm
            As :meth:`train`.

        Returns
        -------
        dict of str to float
            q0 by body coordinate name [m, or modal amplitude].
        """
        *_, q0 = self._assemble(case, rpm)
        return dict(zip(self.body.coords, q0))

    def _assemble(self, case, rpm):
        if case not in CASES:
            raise ModalError(f"case {case!r}: allowed {', '.join(CASES)}")
        if not (rpm >= 0.0 and math.isfinite(rpm)):
            raise ModalError(f"rpm {rpm!r}: must be a finite speed >= 0")
        support, contact = CASES[case]
        omega = rpm * math.pi / 30.0
        dofs = self.dofs(contact)
        a = _Assembly(len(dofs), {d: k for k, d in enumerate(dofs)})
        terms = self._throw_masses(contact)
        self._body_stiffness(a, terms, omega)
        self._drive_line(a)
        self._throws(a, contact)
        films = self._journals(a, support, omega)
        held = [a.ix[f"{jn}.{d}"] for jn in self.journals for d in ("ux", "uy")] if support == "rigid" else []
        q0 = self._running_deflection(a, terms, omega, held)
        self._body_inertia(a, terms, omega, q0)
        self._film_moments(a, films, omega, q0)
        return a, dofs, held, q0

    def _running_deflection(self, a, terms, omega: float, held: list) -> np.ndarray:
        """q0 of the body running at ω: (K − ω²M_c + films + contact) z0 = ω²a − drag
        (:meth:`_running_force`) over q and the crossheads, the frame and the drive line
        held."""
        nq, drive = self.body.n, [a.ix[d] for d in ("frame.rz", "hub_motor.rz", "rotor.rz") if d in a.ix]
        free = np.setdiff1d(np.arange(len(a.ix)), held + drive)
        f = np.zeros(len(a.ix))
        f[1:1 + nq] = self._running_force(terms, omega)
        z0 = np.zeros(len(a.ix))
        z0[free] = np.linalg.solve((a.Ks + a.Kx)[np.ix_(free, free)], f[free])
        return z0[1:1 + nq]

    def _running_force(self, terms, omega: float) -> np.ndarray:
        """The steady loads of the rigid rotation on q: the throws' unbalance ω²a and the
        drag c_abs·ω on each pin's spin."""
        f = omega ** 2 * terms.a
        for k, pn in enumerate(self.pins):
            f = f - self.spec.crank.c_abs[k] * omega * self.body.row(pn, "rz")
        return f

    def _throw_masses(self, contact: bool) -> _Terms:
        """The body's terms with m_rot and the mean reciprocating mass at every pin (the
        tangential part left to the crosshead under pin contact)."""
        p, body = self.spec.crank, self.body
        H_rad, H_tan = reciprocating_mean(p.r, p.l)
        terms = _Terms(body)
        for k, pn in enumerate(self.pins):
            x0 = body.pin_x0[pn]
            e_r = x0 / np.linalg.norm(x0)
            e_t = _QUARTER @ e_r
            Mt = p.m_rot[k] * np.eye(2) + p.m_rec[k] * H_rad * np.outer(e_r, e_r)
            if not contact:
                Mt = Mt + p.m_rec[k] * H_tan * np.outer(e_t, e_t)
            terms.add_point_mass((body.index(f"{pn}.ux"), body.index(f"{pn}.uy")), x0, Mt)
        return terms

    def _body_stiffness(self, a, t: _Terms, omega: float) -> None:
        """The body's stiffness with the centrifugal softening on q, and its energy parts."""
        q = slice(1, 1 + self.body.n)
        a.Ks[q, q] = self.body.K - omega ** 2 * t.Mc
        for c in fe.CATEGORIES:
            a.parts[c][q, q] = self.parts_q[c]

    def _body_inertia(self, a, t: _Terms, omega: float, q0) -> None:
        """Mass, gyroscopic and βK terms on (θ, q) at the deflection q0: mass
        [[J(q0) + J_hub_crank, b(q0)ᵀ], [b(q0), M]], on θ 2ω(a + M_c q0)ᵀq̇, on q
        −2ω(a + M_c q0)δθ̇ and ω(G − Gᵀ)q̇."""
        p = self.spec.crank
        q = slice(1, 1 + self.body.n)
        acq = t.a + t.Mc @ q0
        b = t.s + t.G @ q0
        a.M[0, 0] += t.J0 + 2 * t.a @ q0 + q0 @ t.Mc @ q0 + p.J_hub_crank
        a.M[0, q] += b
        a.M[q, 0] += b
        a.M[q, q] += t.M
        a.C[0, q] += 2 * omega * acq
        a.C[q, 0] += -2 * omega * acq
        a.C[q, q] += omega * (t.G - t.G.T) + _fe_damping_ratio(p) * self.body.K

    def _drive_line(self, a) -> None:
        """Coupling frame–hub_m, hub_m's inertia, the motor shaft to the held or free rotor."""
        sp, p = self.spec, self.spec.crank
        a.M[a.ix["hub_motor.rz"], a.ix["hub_motor.rz"]] += p.J_hub_motor
        a.spring({"hub_motor.rz": 1.0, "frame.rz": -1.0}, p.k_coupling, p.c_coupling)
        if sp.motor_inertia is None:
            a.spring({"hub_motor.rz": 1.0}, p.k_motor_shaft, p.c_motor_shaft)
        else:
            a.M[a.ix["rotor.rz"], a.ix["rotor.rz"]] += sp.motor_inertia
            a.spring({"rotor.rz": 1.0, "hub_motor.rz": -1.0}, p.k_motor_shaft, p.c_motor_shaft)

    def _throws(self, a, contact: bool) -> None:
        """Throw drag on each pin's spin; with contact, each crosshead on its spring."""
        sp, p, body = self.spec, self.spec.crank, self.body
        _, H_tan = reciprocating_mean(p.r, p.l)
        for k, pn in enumerate(self.pins):
            spin = {"frame.rz": 1.0}
            for m in np.flatnonzero(body.row(pn, "rz")):
                spin[body.coords[m]] = float(body.row(pn, "rz")[m])
            a.damper(spin, p.c_abs[k])
            if contact:
                x0 = body.pin_x0[pn]
                r = float(np.linalg.norm(x0))
                e_t = _QUARTER @ x0 / r
                lever = math.sqrt(H_tan)
                tie = {f"crosshead_{k + 1}": 1.0, "frame.rz": -lever * r,
                       f"{pn}.ux": -lever * e_t[0], f"{pn}.uy": -lever * e_t[1]}
                a.M[a.ix[f"crosshead_{k + 1}"], a.ix[f"crosshead_{k + 1}"]] += p.m_rec[k]
                a.spring(tie, (sp.pin or PinContact.from_crank(p, k)).stiffness())

    def _journals(self, a, support: str, omega: float) -> list:
        """Films in the body frame (revolution average with the transport term); returns
        [(journal DOF indices, K_body, C_body)] (none for rigid journals)."""
        sp, films = self.spec, []
        if support == "rigid":
            return films
        for j, jn in enumerate(self.journals):
            jj = [a.ix[f"{jn}.ux"], a.ix[f"{jn}.uy"]]
            b = self.bearing(j)
            Kb, Cb = (np.asarray(v, float) for v in sp.coefficients(b.W_static, b.L, b.D, b.c, b.mu, omega))
            if not (np.all(np.isfinite(Kb)) and np.all(np.isfinite(Cb))):
                raise ModalError(f"bearing {j + 1}: non-finite film coefficients at {omega * 30 / math.pi:g} rpm")
            C_body = frame_average(Cb)
            K_body = frame_average(Kb) + omega * C_body @ _QUARTER
            D = np.diag(np.diag(K_body))
            a.Ks[np.ix_(jj, jj)] += D
            a.parts["bending"][np.ix_(jj, jj)] += D
            a.Kx[np.ix_(jj, jj)] += K_body - D
            a.C[np.ix_(jj, jj)] += C_body
            films.append((jj, K_body, C_body))
        return films

    @staticmethod
    def _film_moments(a, films, omega: float, q0) -> None:
        """The films' terms of the deflected journal u0: its moment (Ĵu)·F on θ and the
        force −CĴu0·δθ̇ of the transport, linearised (they vanish at u0 = 0)."""
        for jj, K, C in films:
            u0 = q0[np.array(jj) - 1]
            F0 = -K @ u0
            Ju0 = _QUARTER @ u0
            a.Kx[0, jj] += -(_QUARTER.T @ F0) + K.T @ Ju0      # −∂[(Ĵu)·F]/∂u, moved to the left
            a.C[0, jj] += C.T @ Ju0
            a.C[0, 0] += Ju0 @ C @ Ju0
            a.C[jj, 0] += C @ Ju0


class _Assembly:
    """The matrices while :meth:`BodyTrainBuilder.train` assembles them."""

    def __init__(self, n, ix):
        self.ix = ix
        self.M, self.Ks, self.Kx, self.C = (np.zeros((n, n)) for _ in range(4))
        self.parts = {c: np.zeros((n, n)) for c in fe.CATEGORIES}

    def _vector(self, coeffs: dict) -> np.ndarray:
        v = np.zeros(len(self.ix))
        for name, c in coeffs.items():
            v[self.ix[name]] += c
        return v

    def spring(self, coeffs: dict, k: float, damp: float = 0.0) -> None:
        """A torsion-category spring k and damper on the combination Σ c·z[name]."""
        v = self._vector(coeffs)
        self.Ks += k * np.outer(v, v)
        self.parts["torsion"] += k * np.outer(v, v)
        self.C += damp * np.outer(v, v)

    def damper(self, coeffs: dict, c: float) -> None:
        v = self._vector(coeffs)
        self.C += c * np.outer(v, v)


#: the linear trains a modal analysis can take: the spinning body (this module) or the
#: beam FE train of :mod:`.modal`
MODELS = ("body", "train")


def builder_for(spec: TrainSpec, model: str = "auto"):
    """The builder of a scenario's modal analysis.

    Parameters
    ----------
    spec : modal.TrainSpec
        From :func:`modal.spec_from_system`.
    model : str
        ``"body"`` (:class:`BodyTrainBuilder`, the body the ``fe`` crank train
        integrates), ``"train"`` (:class:`modal.TrainBuilder`) or ``"auto"``: body when
        ``spec.crank.shaft_model`` is fe, else train.

    Returns
    -------
    BodyTrainBuilder or modal.TrainBuilder
        Either has ``train(case, rpm)`` returning a :class:`modal.Train`.

    Raises
    ------
    ModalError
        An unknown ``model``, or from the builder.
    """
    from .modal import TrainBuilder

    if model == "auto":
        model = "body" if spec.crank.shaft_model == "fe" else "train"
    if model not in MODELS:
        raise ModalError(f"model {model!r}: allowed auto, {', '.join(MODELS)}")
    return BodyTrainBuilder(spec) if model == "body" else TrainBuilder(spec)

