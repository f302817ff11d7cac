"""The lumped torsional chain as an openTorsion model: an independent code for the same
mass-elastic table (``cosimshaft machine check FILE --opentorsion`` and the tests compare
their natural frequencies). openTorsion is a test dependency, not a runtime one."""
from __future__ import annotations

import numpy as np

from .chain import TorsionalChain


def to_opentorsion(chain: TorsionalChain):
    """An ``opentorsion.Assembly`` of ``chain``: a ``Disk`` a station (node = station
    index, its effective inertia and its damping to ground) and a ``Shaft`` a connection
    (its stiffness and damping, no inertia of its own).

    Raises
    ------
    ImportError
        openTorsion is not installed (``pip install opentorsion``).
    """
    try:
        import opentorsion as ot
    except ImportError as exc:
        raise ImportError("the openTorsion cross-check needs openTorsion: pip install opentorsion "
                          f"(a test dependency of cosimshaft; {exc})") from None
    disks = [ot.Disk(i, I=float(J), c=float(c)) for i, (J, c) in enumerate(zip(chain.inertia, chain.damping_ground))]
    shafts = [ot.Shaft(a, b, L=None, odl=None, k=float(k), c=float(c)) for a, b, k, c in chain.connections]
    return ot.Assembly(shafts, disk_elements=disks)


def opentorsion_frequencies(assembly) -> np.ndarray:
    """Undamped natural frequencies [Hz] of an openTorsion assembly, ascending, without
    the rigid-body mode(s) of a free train (as :meth:`TorsionalChain.natural_frequencies`)."""
    lam, _ = assembly.undamped_modal_analysis()
    w2 = np.sort(np.real(lam))
    w2 = w2[w2 > 1e-9 * max(abs(w2).max(), 1.0)]
    return np.sqrt(w2) / (2 * np.pi)
