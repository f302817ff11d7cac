"""Where machine files are: the shipped ones and a name or path given by a user."""
from __future__ import annotations

from pathlib import Path

MACHINES = Path(__file__).resolve().parents[1] / "data" / "machines"
#: the paper's compressor, the machine of the embedded scenarios
DEFAULT_MACHINE = "paper-4throw"


def shipped_machines() -> list[str]:
    """Names of the machine files shipped with cosimshaft."""
    return sorted(p.stem for p in MACHINES.glob("*.toml"))


def resolve_path(ref: str | Path) -> Path:
    """A machine file: ``ref`` itself when it exists, else the shipped machine of that name."""
    p = Path(ref)
    if p.exists() or p.parent != Path("."):
        return p
    shipped = MACHINES / f"{p.stem if p.suffix == '.toml' else p.name}.toml"
    return shipped if shipped.exists() else p
