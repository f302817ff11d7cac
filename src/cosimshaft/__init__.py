"""cosimshaft — FMI 2.0 co-simulation components for torsional and lateral vibration
studies of motor-driven reciprocating compressors whose joints have clearance."""

__version__ = "0.1.0"
