"""The crank train's stepper as compiled C: CasADi-generated RK4 substep and outputs,
plus a small C driver that runs n substeps in one call (no Python loop), loaded
through ctypes.

Built at ``cosimshaft build`` time into the CrankTrain FMU's resources
(``cranktrain_stepper.so``, sources beside it), or on demand into a cache folder for
use outside an FMU (tests, the monolithic reference).
"""
from __future__ import annotations

import ctypes
import hashlib
import inspect
import tempfile
from pathlib import Path

import numpy as np

from ..physics import crank_train as ct
from ..physics import pin_contact, slider_crank
from .native import casadi_c, compile_shared

LIB_NAME = "cranktrain_stepper.so"

DRIVER_C = r"""
/* n RK4 substeps of the crank train in one call; outputs at the end. Two generated
   variants: ct_* (lumped journals) and ctb_* (journals' lateral block, FE shaft), chosen
   by p[P_LATERAL] (1: the FE shaft's 5th journal exists). */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "ct_gen.h"

#define NX %(NX)d
#define P_LATERAL %(P_LATERAL)d
#define EXPORT __attribute__((visibility("default")))

static casadi_int *iw_s = 0, *iw_o = 0;
static casadi_real *w_s = 0, *w_o = 0;

static int ensure_work(void) {
    if (w_s) return 0;
    casadi_int na, nr, ni, nw, ni2, nw2;
    ct_rk4_work(&na, &nr, &ni, &nw);
    ctb_rk4_work(&na, &nr, &ni2, &nw2);
    if (ni2 > ni) ni = ni2;
    if (nw2 > nw) nw = nw2;
    iw_s = (casadi_int*)calloc(ni + 1, sizeof(casadi_int));
    w_s = (casadi_real*)calloc(nw + 1, sizeof(casadi_real));
    ct_out_work(&na, &nr, &ni, &nw);
    ctb_out_work(&na, &nr, &ni2, &nw2);
    if (ni2 > ni) ni = ni2;
    if (nw2 > nw) nw = nw2;
    iw_o = (casadi_int*)calloc(ni + 1, sizeof(casadi_int));
    w_o = (casadi_real*)calloc(nw + 1, sizeof(casadi_real));
    return (w_s && w_o && iw_s && iw_o) ? 0 : -1;
}

/* Returns 0 on success, k > 0 when substep k produced a non-finite state (x keeps
   the last finite state), -1 when out of memory. */
EXPORT int ct_step(double *x, const double *u, const double *p, double h, int n) {
    double xn[NX];
    const casadi_real *arg[4];
    casadi_real *res[1];
    if (ensure_work()) return -1;
    int (*rk4)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int) =
        p[P_LATERAL] != 0.0 ? ctb_rk4 : ct_rk4;
    for (int k = 0; k < n; ++k) {
        arg[0] = x; arg[1] = u; arg[2] = p; arg[3] = &h;
        res[0] = xn;
        rk4(arg, res, iw_s, w_s, 0);
        for (int i = 0; i < NX; ++i)
            if (!isfinite(xn[i])) return k + 1;
        memcpy(x, xn, sizeof(xn));
    }
    return 0;
}

EXPORT int ct_outputs(const double *x, const double *u, const double *p, double *y) {
    const casadi_real *arg[3] = {x, u, p};
    casadi_real *res[1] = {y};
    if (ensure_work()) return -1;
    if (p[P_LATERAL] != 0.0) ctb_out(arg, res, iw_o, w_o, 0);
    else ct_out(arg, res, iw_o, w_o, 0);
    return 0;
}
"""


def source_hash() -> str:
    """Hash of everything the generated code depends on (rebuild when it changes)."""
    h = hashlib.sha256()
    for mod in (ct, pin_contact, slider_crank):
        h.update(inspect.getsource(mod).encode())
    h.update(DRIVER_C.encode())
    return h.hexdigest()[:16]


def generate(out_dir: Path) -> list[Path]:
    """Write ct_gen.c/.h and ct_driver.c into out_dir."""
    out_dir = Path(out_dir)
    _, g, rk4 = ct.functions(False)
    _, gb, rk4b = ct.functions(True)
    casadi_c("ct_gen.c", (rk4, g, rk4b, gb), out_dir, casadi_int="long long int")
    (out_dir / "ct_driver.c").write_text(DRIVER_C % {"NX": ct.NX, "P_LATERAL": ct.P_LATERAL})
    return [out_dir / "ct_gen.c", out_dir / "ct_gen.h", out_dir / "ct_driver.c"]


def build_library(out_dir: Path) -> Path:
    """Generate and compile ``cranktrain_stepper.so`` (with its sources) into out_dir."""
    out_dir = Path(out_dir)
    srcs = generate(out_dir)
    lib = out_dir / LIB_NAME
    compile_shared([srcs[0], srcs[2]], [out_dir], lib)
    (out_dir / "cranktrain_stepper.hash").write_text(source_hash())
    return lib


def cached_library(cache: Path | None = None) -> Path:
    """The compiled stepper for the current sources, built once into a cache folder
    (``cranktrain/`` of :func:`~cosimshaft.physics.reynolds_sor.cache_root`: the checkout's
    ``build/``, $COSIMSHAFT_CACHE, or a temporary folder for an installed package)."""
    from ..physics.reynolds_sor import cache_root
    base = Path(cache or cache_root()) / "cranktrain" / source_hash()
    lib = base / LIB_NAME
    if not lib.exists():
        tmp = Path(tempfile.mkdtemp(prefix="ct_", dir=base.parent if base.parent.exists() else None))
        build_library(tmp)
        base.parent.mkdir(parents=True, exist_ok=True)
        try:
            tmp.rename(base)
        except OSError:          # built concurrently by another process: use theirs
            pass
    return lib


_DP = ctypes.POINTER(ctypes.c_double)


class CompiledStepper:
    """ctypes front of the compiled stepper: one native call per communication step.

    The state, input, parameter and output vectors live in buffers owned here, whose
    ctypes pointers are made once (building them per call cost ≈ 1.5 µs each)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.lib = ctypes.CDLL(str(self.path))
        self.lib.ct_step.argtypes = [_DP, _DP, _DP, ctypes.c_double, ctypes.c_int]
        self.lib.ct_step.restype = ctypes.c_int
        self.lib.ct_outputs.argtypes = [_DP, _DP, _DP, _DP]
        self.lib.ct_outputs.restype = ctypes.c_int
        self._x, self._u = np.zeros(ct.NX), np.zeros(ct.NU)
        self._p, self._y = np.zeros(ct.NP), np.zeros(len(ct.OUTPUT_NAMES))
        self._px, self._pu, self._pp, self._py = (b.ctypes.data_as(_DP) for b in (self._x, self._u, self._p, self._y))

    def _load(self, x, u, p):
        self._x[:] = x
        self._u[:] = u
        if p is not self._p_src:        # the parameter vector is the same object every step
            self._p[:] = p
            self._p_src = p

    _p_src = None

    def step(self, x: np.ndarray, u: np.ndarray, p: np.ndarray, h: float, n: int) -> np.ndarray:
        self._load(x, u, p)
        rc = self.lib.ct_step(self._px, self._pu, self._pp, h, n)
        if rc != 0:
            raise FloatingPointError(f"crank-train state became non-finite in substep {rc} of {n} "
                                     f"(h = {h:.3g} s): the step is too large for the contact stiffness")
        return self._x.copy()

    def outputs(self, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        self._load(x, u, p)
        self.lib.ct_outputs(self._px, self._pu, self._pp, self._py)
        return self._y.copy()
