"""Test FMU: one mass of a two-mass oscillator split across two FMUs.

m·x'' = −k·x − c·v − k_c (x − x_o) − c_c (v − v_o) + F_c + F_load·[t ≥ t_load]; inputs
F_c (a coupling force computed by the other FMU) and x_o, v_o (the other mass, for a
coupling spring and damper held here), outputs x, v. Two instances with k_c, c_c set make
the displacement-coupled split (no direct feedthrough); with k_c = c_c = 0 and the
Osc7Coupler FMU the force-coupled one. Integrated exactly for an input held over the step (matrix
exponential; a step across t_load is split there), so a master's error is its coupling
error alone.
"""
import numpy as np
from scipy.linalg import expm

from cosimshaft.fmubuild.slave import CosimSlave


class Osc7Mass(CosimSlave):
    description = "Two-mass oscillator, mass 1 (tests)"
    state_attrs = ("_z",)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("m", 1.0, "Mass", "kg", min=0.0)
        self.parameter("k", 40.0, "Spring to ground", "N/m", min=0.0)
        self.parameter("c", 0.2, "Damper to ground", "N.s/m", min=0.0)
        self.parameter("k_c", 0.0, "Coupling spring to the other mass", "N/m", min=0.0)
        self.parameter("c_c", 0.0, "Coupling damper to the other mass", "N.s/m", min=0.0)
        self.parameter("x0", 0.1, "Initial displacement", "m")
        self.parameter("v0", 0.0, "Initial velocity", "m/s")
        self.parameter("F_load", 0.0, "Load force applied from t_load on", "N")
        self.parameter("t_load", 1e9, "Time of the load step", "s")
        self.input("F_c", 0.0, "Coupling force on the mass", "N")
        self.input("x_o", 0.0, "Displacement of the other mass", "m")
        self.input("v_o", 0.0, "Velocity of the other mass", "m/s")
        self.output("x", 0.0, "Displacement", "m")
        self.output("v", 0.0, "Velocity", "m/s")
        self._z = np.zeros(2)
        self._cache = {}

    def check_parameters(self):
        self.require(self.m > 0, "m", "must be > 0")

    def setup(self):
        self._z = np.array([self.x0, self.v0])
        self.x, self.v = float(self._z[0]), float(self._z[1])

    def _advance(self, z, f, dt):
        key = round(dt, 15)
        P = self._cache.get(key)
        if P is None:
            M = np.zeros((5, 5))
            M[0, 1] = 1.0
            M[1, :] = [-(self.k + self.k_c) / self.m, -(self.c + self.c_c) / self.m,
                       1.0 / self.m, self.k_c / self.m, self.c_c / self.m]
            P = self._cache[key] = expm(M * dt)
        return P[:2, :2] @ z + P[:2, 2:] @ np.array([f, self.x_o, self.v_o])

    def step(self, t, dt):
        z = self._z
        if t < self.t_load < t + dt:
            z = self._advance(z, self.F_c, self.t_load - t)
            z = self._advance(z, self.F_c + self.F_load, t + dt - self.t_load)
        else:
            z = self._advance(z, self.F_c + (self.F_load if t >= self.t_load else 0.0), dt)
        self._z = z
        self.x, self.v = float(z[0]), float(z[1])
