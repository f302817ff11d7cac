"""The :class:`Machine`: one train, every value in SI, as read and checked from a machine
file (:func:`cosimshaft.machine.read.load_machine`). Everything else takes the machine's
sizes and parameters from here; nothing else reads the file."""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class Station:
    """A station of the train: ``inertia`` [kg·m²], ``damping`` to ground [N·m·s/rad],
    ``throw``: the crank throw it is (1-based), or None."""
    name: str
    inertia: float
    damping: float = 0.0
    throw: int | None = None


@dataclass(frozen=True)
class Shaft:
    """A connection between two stations: ``stiffness`` [N·m/rad], ``damping``
    [N·m·s/rad]; ``coupling``: the torques at its ends are the measured sections."""
    start: str
    end: str
    stiffness: float
    damping: float = 0.0
    coupling: bool = False


@dataclass(frozen=True)
class Throw:
    """A crank throw: angles [rad], masses [kg], ``pin_clearance`` [m]."""
    phase: float = 0.0
    cylinder_angle: float = 0.0
    reciprocating_mass: float = 30.0
    rotating_mass: float = 10.0
    pin_clearance: float = 0.0
    contact_model: str = "ln"
    restitution: float = 0.9
    small_end_mass: float = 5.0


@dataclass(frozen=True)
class Pin:
    """The crosshead pins' geometry [m], materials [Pa], friction and contact damping."""
    radius: float = 0.035
    length: float = 0.080
    E_pin: float = 2.07e11
    nu_pin: float = 0.29
    E_bush: float = 1.10e11
    nu_bush: float = 0.34
    mu_static: float = 0.10
    mu_dynamic: float = 0.08
    v_stiction: float = 1.0e-3
    v_dynamic: float = 1.0e-2
    C_max: float = 1.0e5
    h_max: float = 1.0e-5


@dataclass(frozen=True)
class Crankshaft:
    """Crank radius and conrod length [m], the throws in throw order, the pins."""
    crank_radius: float
    conrod_length: float
    throws: tuple = ()
    pin: Pin = field(default_factory=Pin)


@dataclass(frozen=True)
class Bearing:
    """A main bearing: sizes [m], ``viscosity`` [Pa·s], ``film`` model,
    ``static_load`` [N], ``journal_mass`` [kg], ``linearisation_speed`` [rad/s] (None:
    the machine's rated speed)."""
    diameter: float
    length: float
    clearance: float
    viscosity: float
    film: str = "nonlinear"
    static_load: float = 1344.0
    journal_mass: float = 40.0
    name: str = ""
    linearisation_speed: float | None = None


@dataclass(frozen=True)
class Cylinder:
    """A cylinder on throw ``throw``: sizes [m], pressures [Pa], clearance ratios."""
    throw: int
    bore: float
    acting: str = "double"
    rod_diameter: float = 0.045
    suction_pressure: float = 1.0e6
    discharge_pressure: float = 2.5e6
    clearance_head: float = 0.15
    clearance_crank: float = 0.18


@dataclass(frozen=True)
class Gas:
    """The gas of every cylinder: polytropic exponents, valve-loss fractions, an optional
    measured p(θ) table (absolute path, "" for the indicator cycle)."""
    n_compression: float = 1.30
    n_expansion: float = 1.25
    loss_suction: float = 0.03
    loss_discharge: float = 0.04
    table_file: str = ""


@dataclass(frozen=True)
class LoadStep:
    """An operating point: deactivated ends (``"1he"``, ``"3ce"``), pressure factors."""
    name: str
    unloaded: tuple = ()
    suction_pressure_factor: float = 1.0
    discharge_pressure_factor: float = 1.0


@dataclass(frozen=True)
class Motor:
    """The driver's data sheet: ``rated_power`` [W], speeds [rad/s], ``line_frequency`` [Hz]."""
    model: str = "prescribed"
    rated_power: float = 250e3
    rated_speed: float | None = None
    poles: int = 4
    line_frequency: float = 50.0
    breakdown_torque_ratio: float = 2.2
    efficiency: float = 0.95
    line_voltage: float | None = None


@dataclass(frozen=True)
class Machine:
    """One train, every value in SI.

    Attributes
    ----------
    name, description : str
    rated_speed, min_speed, max_speed : float
        Crankshaft speeds [rad/s].
    motor : Motor
    stations : tuple of Station
        In train order from the driver; the first is the motor rotor.
    shafts : tuple of Shaft
    crankshaft : Crankshaft or None
        None: a train with no throws (valid for modal analysis, not for a run in time).
    bearings, cylinders, load_steps : tuple
    gas : Gas
    source : str
        The file it was read from ("" when built in code).
    """
    name: str
    rated_speed: float
    stations: tuple
    shafts: tuple
    motor: Motor = field(default_factory=Motor)
    crankshaft: Crankshaft | None = None
    bearings: tuple = ()
    cylinders: tuple = ()
    gas: Gas = field(default_factory=Gas)
    load_steps: tuple = ()
    description: str = ""
    min_speed: float | None = None
    max_speed: float | None = None
    source: str = field(default="", compare=False)

    # ---- sizes ------------------------------------------------------------------------
    @property
    def n_throws(self) -> int:
        return len(self.crankshaft.throws) if self.crankshaft else 0

    @property
    def n_bearings(self) -> int:
        return len(self.bearings)

    @property
    def speed_range(self) -> tuple[float, float]:
        """(minimum, maximum) continuous speed [rad/s] (the rated speed where not given)."""
        return (self.min_speed or self.rated_speed, self.max_speed or self.rated_speed)

    @property
    def rated_rpm(self) -> float:
        return self.rated_speed * 30.0 / math.pi

    def station(self, name: str) -> Station:
        return next(s for s in self.stations if s.name == name)

    def throw_station(self, i: int) -> Station:
        """The station of throw ``i`` (1-based)."""
        return next(s for s in self.stations if s.throw == i)

    def cylinder_of(self, i: int) -> Cylinder | None:
        """The cylinder on throw ``i`` (1-based), or None."""
        return next((c for c in self.cylinders if c.throw == i), None)

    # ---- identity ---------------------------------------------------------------------
    def as_dict(self) -> dict:
        """Every value (SI), as plain data: what :meth:`content_hash` hashes and
        ``machine show --json`` prints."""
        d = asdict(self)
        d.pop("source")
        return d

    def content_hash(self) -> str:
        """12 hex digits of the SHA-256 of :meth:`as_dict` (the FMUs' GUIDs and the build
        cache key carry it)."""
        text = json.dumps(self.as_dict(), sort_keys=True, default=float)
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    def relative(self, path: str) -> Path:
        """``path`` relative to the machine file's folder (absolute paths stay)."""
        p = Path(path)
        return p if p.is_absolute() or not self.source else Path(self.source).parent / p
