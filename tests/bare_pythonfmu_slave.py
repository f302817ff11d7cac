"""Test FMU: the smallest pythonfmu slave (one output), the same-process reference of what
pythonfmu's runtime costs per instantiate/free cycle with no model behind it."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class BareSlave(Fmi2Slave):
    description = "Bare pythonfmu slave (memory reference of the tests)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 1.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.y = 1.0 + current_time
        return True
