"""Test FMU: mass 2 of a two-mass oscillator with the coupling spring and damper.

m·x'' = −k·x − c·v − F_c, F_c = k_c (x − x_1) + c_c (v − v_1) (the force this FMU puts on
mass 1); inputs x_1, v_1, outputs x, v, F_c. Integrated exactly for inputs held over the
step (matrix exponential).
"""
import numpy as np
from scipy.linalg import expm

from cosimshaft.fmubuild.slave import CosimSlave


class Osc7Coupler(CosimSlave):
    description = "Two-mass oscillator, mass 2 and the coupling (tests)"
    state_attrs = ("_z",)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("m", 1.0, "Mass", "kg", min=0.0)
        self.parameter("k", 40.0, "Spring to ground", "N/m", min=0.0)
        self.parameter("c", 0.2, "Damper to ground", "N.s/m", min=0.0)
        self.parameter("k_c", 100.0, "Coupling spring", "N/m", min=0.0)
        self.parameter("c_c", 0.5, "Coupling damper", "N.s/m", min=0.0)
        self.parameter("x0", 0.0, "Initial displacement", "m")
        self.parameter("v0", 0.0, "Initial velocity", "m/s")
        self.input("x_1", 0.0, "Displacement of mass 1", "m")
        self.input("v_1", 0.0, "Velocity of mass 1", "m/s")
        self.output("x", 0.0, "Displacement", "m")
        self.output("v", 0.0, "Velocity", "m/s")
        self.output("F_c", 0.0, "Coupling force on mass 1", "N")
        self._z = np.zeros(2)
        self._cache = {}

    def check_parameters(self):
        self.require(self.m > 0, "m", "must be > 0")

    def _publish(self):
        self.x, self.v = float(self._z[0]), float(self._z[1])
        self.F_c = self.k_c * (self.x - self.x_1) + self.c_c * (self.v - self.v_1)

    def setup(self):
        self._z = np.array([self.x0, self.v0])
        self._publish()

    def step(self, t, dt):
        key = round(dt, 15)
        P = self._cache.get(key)
        if P is None:
            M = np.zeros((4, 4))
            M[0, 1] = 1.0
            M[1, 0] = -(self.k + self.k_c) / self.m
            M[1, 1] = -(self.c + self.c_c) / self.m
            M[1, 2], M[1, 3] = self.k_c / self.m, self.c_c / self.m
            P = self._cache[key] = expm(M * dt)
        u = np.array([self.x_1, self.v_1])
        self._z = P[:2, :2] @ self._z + P[:2, 2:] @ u
        self._publish()
