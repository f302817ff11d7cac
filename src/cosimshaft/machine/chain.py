"""The lumped torsional chain of a machine: station inertias (a throw's with its conrod's
rotating share m_rot·r² and its reciprocating mean m_rec·mean(x'²)), connection
stiffnesses and dampings, and its natural frequencies with the motor rotor free or held."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from cosimshaft.physics.slider_crank import mean_dx_dtheta_sq

from .model import Machine


@dataclass(frozen=True)
class TorsionalChain:
    """A lumped torsional train in station order.

    Attributes
    ----------
    names : tuple of str
    inertia : ndarray
        Effective station inertias [kg·m²].
    damping_ground : ndarray
        Absolute dampings [N·m·s/rad].
    connections : tuple of (int, int, float, float)
        (station index, station index, stiffness [N·m/rad], damping [N·m·s/rad]).
    """
    names: tuple
    inertia: np.ndarray
    damping_ground: np.ndarray
    connections: tuple

    def matrices(self, rotor_held: bool = False):
        """M, K, C [SI] over the stations (``rotor_held``: the first station, the motor
        rotor, is held at the prescribed speed, so its DOF is removed)."""
        n = len(self.names)
        M, K, C = np.diag(self.inertia), np.zeros((n, n)), np.diag(self.damping_ground)
        for a, b, k, c in self.connections:
            for X, v in ((K, k), (C, c)):
                X[a, a] += v
                X[b, b] += v
                X[a, b] -= v
                X[b, a] -= v
        if rotor_held:
            M, K, C = M[1:, 1:], K[1:, 1:], C[1:, 1:]
        return M, K, C

    def natural_frequencies(self, rotor_held: bool = False) -> np.ndarray:
        """Undamped natural frequencies [Hz], ascending, without the rigid-body mode of a
        free train."""
        f, _ = self.modes(rotor_held)
        return f

    def modes(self, rotor_held: bool = False):
        """(frequencies [Hz], mode shapes as columns, each scaled to a largest entry of 1)
        of the undamped chain; a free train's rigid-body mode left out."""
        M, K, _ = self.matrices(rotor_held)
        w2, V = scipy.linalg.eigh(K, M)
        keep = w2 > 1e-9 * max(abs(w2).max(), 1.0)
        w2, V = w2[keep], V[:, keep]
        V = V / V[np.argmax(abs(V), axis=0), np.arange(V.shape[1])]
        return np.sqrt(w2) / (2 * np.pi), V


def throw_inertia(machine: Machine, i: int) -> float:
    """The torsional inertia of throw ``i`` (1-based) in the linear chain [kg·m²]: its own,
    plus m_rot·r², plus m_rec·mean(x'²)."""
    c = machine.crankshaft
    t = c.throws[i - 1]
    own = machine.throw_station(i).inertia
    return own + t.rotating_mass * c.crank_radius ** 2 + t.reciprocating_mass * mean_dx_dtheta_sq(
        c.crank_radius, c.conrod_length)


def torsional_chain(machine: Machine) -> TorsionalChain:
    """The machine's lumped torsional chain (stations in file order)."""
    names = tuple(s.name for s in machine.stations)
    J = np.array([throw_inertia(machine, s.throw) if s.throw else s.inertia for s in machine.stations])
    cg = np.array([s.damping for s in machine.stations])
    conns = tuple((names.index(s.start), names.index(s.end), s.stiffness, s.damping) for s in machine.shafts)
    return TorsionalChain(names, J, cg, conns)
