r"""Fatigue of the crankshaft's fillets: rainflow counting of a stress history (ASTM E1049,
the ``rainflow`` package), a stress–life curve with endurance limit and Goodman's
mean-stress correction, and Miner's sum.

Material and curve (the shaft: 42CrMo4 quenched and tempered, EN 10083-3, diameter 40–100
mm: R_m 900–1100 MPa; the minimum is taken). The formulas are Shigley's Mechanical
Engineering Design (10th ed., §6-7…6-9):

* unnotched endurance limit S_e' = 0.5·S_ut (S_ut ≤ 1400 MPa), Marin factors
  k_a = 4.51·S_ut^−0.265 (machined surface, S_ut in MPa) and k_b = 1.51·d^−0.157 (size,
  51 < d ≤ 254 mm, d in mm): S_e = k_a·k_b·S_e';
* the high-cycle line through f·S_ut at 10³ cycles and S_e at 10⁶: σ_a = a·N^b with
  a = (f·S_ut)²/S_e, b = −log₁₀(f·S_ut/S_e)/3, f = 1.06 − 2.8e-3·S + 6.9e-6·S² (S the
  ultimate strength in kpsi, 70 < S < 200);
* mean stress by the Goodman line: the fully reversed amplitude σ_ar = σ_a/(1 − σ_m/S_ut)
  (σ_m > 0; a compressive mean is not credited);
* below the endurance limit a cycle does no damage; at or above S_ut it fails at once.

The fillet stresses taken (the crank train's ``sigma_*f``, ``tau_*f``) carry the stress
concentration factors K_b, K_t already, so no fatigue notch factor is applied here.
Bending and torsion combine to a signed von Mises stress (the sign of the principal stress
of the larger magnitude), the usual one-signal reduction for rainflow counting.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import rainflow

MPA = 1e6
KPSI = 6.894757e6


@dataclass(frozen=True)
class ShaftSteel:
    """The stress–life data of the shaft (module doc; SI: Pa, m).

    Attributes
    ----------
    S_ut : float
        Ultimate tensile strength [Pa] (default 900 MPa: 42CrMo4 +QT, 40–100 mm).
    diameter : float
        The section diameter of the size factor [m] (default 0.089, the main journals).
    k_a : float or None
        Surface factor [-]; None: Shigley's machined-surface formula.
    """
    S_ut: float = 900 * MPA
    diameter: float = 0.089
    k_a: float | None = None

    @property
    def surface_factor(self) -> float:
        return self.k_a if self.k_a is not None else 4.51 * (self.S_ut / MPA) ** -0.265

    @property
    def size_factor(self) -> float:
        return 1.51 * (self.diameter * 1e3) ** -0.157

    @property
    def S_e(self) -> float:
        """Endurance limit [Pa]."""
        return self.surface_factor * self.size_factor * 0.5 * self.S_ut

    @property
    def f(self) -> float:
        """Fraction of S_ut at 10³ cycles [-]."""
        s = self.S_ut / KPSI
        return 1.06 - 2.8e-3 * s + 6.9e-6 * s * s

    def check(self) -> list[str]:
        """What is outside the curve's validity (empty: none)."""
        bad = []
        if not 70 * KPSI < self.S_ut <= 1400 * MPA:
            bad.append(f"S_ut = {self.S_ut / MPA:g} MPa: the curve holds for 483…1400 MPa")
        if not 0.051 < self.diameter <= 0.254:
            bad.append(f"diameter = {self.diameter:g} m: the size factor holds for 0.051…0.254 m")
        return bad

    def cycles_to_failure(self, amplitude, mean=0.0) -> np.ndarray:
        """Cycles to crack initiation of cycles of ``amplitude`` and ``mean`` [Pa]
        (arrays broadcast): inf below the endurance limit, 1 at or above S_ut."""
        sa, sm = np.asarray(amplitude, float), np.maximum(np.asarray(mean, float), 0.0)
        with np.errstate(divide="ignore"):
            sar = np.where(sm < self.S_ut, sa / (1.0 - sm / self.S_ut), np.inf)
        a = (self.f * self.S_ut) ** 2 / self.S_e
        b = -math.log10(self.f * self.S_ut / self.S_e) / 3.0
        with np.errstate(divide="ignore", over="ignore"):
            N = (sar / a) ** (1.0 / b)
        return np.where(sar < self.S_e, np.inf, np.where(sar >= self.S_ut, 1.0, N))


def signed_von_mises(sigma, tau) -> np.ndarray:
    """√(σ² + 3τ²) [Pa] with the sign of the principal stress of larger magnitude."""
    sigma, tau = np.asarray(sigma, float), np.asarray(tau, float)
    r = np.sqrt(0.25 * sigma ** 2 + tau ** 2)
    s1, s2 = 0.5 * sigma + r, 0.5 * sigma - r
    sign = np.where(np.abs(s1) >= np.abs(s2), np.sign(s1), np.sign(s2))
    return np.where(sign == 0, 1.0, sign) * np.sqrt(sigma ** 2 + 3 * tau ** 2)


def cycles(stress) -> np.ndarray:
    """Rainflow cycles of a stress history: rows (range, mean, count) [Pa, Pa, -]; a half
    cycle counts 0.5 (ASTM E1049 §5.4.4)."""
    out = [(rng, mean, cnt) for rng, mean, cnt, _, _ in rainflow.extract_cycles(np.asarray(stress, float))]
    return np.array(out, float).reshape(-1, 3)


def miner_damage(stress, material: ShaftSteel = ShaftSteel()) -> float:
    """Miner's sum Σ n_i/N_i of a stress history [-] (its rainflow cycles on the
    material's curve; 1 is crack initiation)."""
    c = cycles(stress)
    if not len(c):
        return 0.0
    N = material.cycles_to_failure(0.5 * c[:, 0], c[:, 1])
    return float(np.sum(c[:, 2] / N))
