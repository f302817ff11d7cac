"""The crank train's CasADi functions of (x, u, p) per stepper variant (:func:`_model`):
the lumped chain (:mod:`.model`) or the spinning FE body (:mod:`.model_body`)."""
from __future__ import annotations

import casadi as ca

from .layout import DEFAULT_LAYOUT, FE_LAYOUT, Layout
from .model import _lumped_equations
from .model_body import body_equations


def _symbols(lay: Layout):
    return ca.SX.sym("x", lay.NX), ca.SX.sym("u", lay.NU), ca.SX.sym("p", lay.NP)


def _model(lateral: int = 0, layout: Layout = DEFAULT_LAYOUT):
    """Symbolic state derivative f(x, u, p), outputs g(x, u, p) and the impact-velocity
    update h(x, p) (CasADi SX) of a variant (:func:`.stepper.variant`) of the crank train
    sized by ``layout``: 0 (False) the lumped chain and journals; 1 (True) fe, the spinning
    FE body on its films (:func:`.model_body.body_equations`); 2 fe on rigid journals (fe:
    :data:`~.layout.FE_LAYOUT` only)."""
    X, U, P = _symbols(layout)
    par = layout.unpack(P)
    if lateral:
        dX, y, imp_update = body_equations(X, U, par, rigid=lateral == 2)
    else:
        dX, y, imp_update = _lumped_equations(X, U, par)
    dX[layout.IDX_TAU] = ca.SX(1.0)
    f = ca.Function("ct_rhs", [X, U, P], [ca.vertcat(*dX)], ["x", "u", "p"], ["xdot"])
    g = ca.Function("ct_out", [X, U, P], [ca.vertcat(*y)], ["x", "u", "p"], ["y"])
    return f, g, imp_update, (X, U, P)


def _damping_model():
    """The fe variant on films: CasADi function (x, u, p) → (ẋ, M_J, C_J), the state
    derivative with the films' damping block (:func:`.model_body._film_damping_block`)
    from one expression graph (they share the mass matrix's factor)."""
    X, U, P = _symbols(FE_LAYOUT)
    dX, _, _, (M, C) = body_equations(X, U, FE_LAYOUT.unpack(P), damping_block=True)
    dX[FE_LAYOUT.IDX_TAU] = ca.SX(1.0)
    return ca.Function("ctb_damping", [X, U, P], [ca.vertcat(*dX), M, C], ["x", "u", "p"], ["xdot", "M_J", "C_J"])
