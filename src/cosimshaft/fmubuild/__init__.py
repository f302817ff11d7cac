"""Building FMUs: pythonfmu packaging, CasADi code generation, the generic FMI 2.0
C wrapper, modelDescription writing."""
