"""The crankshaft as one reduced body in a frame spinning with the crank angle
(physics.spinning_body), against independent references: the full FE model's static
solution, a point mass in a rotating frame (textbook whirl frequencies ω_n ± Ω), the
conservation of energy, and the free vibration of the running body against the
eigenvalues of its linearisation written out in the test."""
import numpy as np
import pytest

from cosimshaft.physics import spinning_body as sb

OMEGA = 1486.0 * np.pi / 30.0     # rad/s, the running speed


@pytest.fixture(scope="module")
def body():
    return sb.build()


def _supported(body, k_support):
    """The body with isotropic springs k_support [N/m] at the journal centres (isotropic:
    the same in the bearing frame and the body frame)."""
    K = body.K.copy()
    for k, c in enumerate(body.coords):
        if c.startswith("journal_"):
            K[k, k] += k_support
    return sb.SpinningBody(**{**body.__dict__, "K": K})


def _rk4(f, y, h, n):
    out = [y]
    for _ in range(n):
        k1 = f(0, y)
        k2 = f(0, y + 0.5 * h * k1)
        k3 = f(0, y + 0.5 * h * k2)
        k4 = f(0, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(y)
    return np.array(out)


def test_static_loads_at_journals_and_pins_match_the_full_fe_model(body):
    """Coupling torque (reacted by tangential pin forces) plus a radial pin force, journals
    held: the reduced body's deflections at every journal and pin and the journal reactions
    equal the full FE solution (Craig–Bampton is static-exact for boundary loads)."""
    m = body.model
    torque, radial = 12e3, 25e3             # N·m, N
    loads = {}
    for k, pin in enumerate(sorted(body.pin_x0)):
        x, y = body.pin_x0[pin]
        rad = np.hypot(x, y)
        t_dir = np.array([-y, x]) / rad
        f = -torque / (4 * rad) * t_dir + (radial * np.array([x, y]) / rad if k == 1 else 0.0)
        loads[f"{pin}.ux"], loads[f"{pin}.uy"] = f
    journals = [c for c in body.coords if c.startswith("journal_")]
    q = sb.static_deflection(body, loads, held=journals)
    reaction = body.K @ q
    # the full model: the same supports, the frame (coupling rotation) held
    held = [m.dof("coupling", "rz"), m.dof("journal_1", "uz")] + [m.dof(*c.split(".")) for c in journals]
    free = np.setdiff1d(np.arange(m.ndof), held)
    f_full = np.zeros(m.ndof)
    for name, v in loads.items():
        f_full[m.dof(*name.split("."))] += v
    u = np.zeros(m.ndof)
    u[free] = np.linalg.solve(m.K[np.ix_(free, free)], f_full[free])
    r_full = m.K @ u - f_full
    scale_u = np.abs(u).max()
    for c in body.coords:
        if not c.startswith("mode_"):
            assert abs(q[body.index(c)] - u[m.dof(*c.split("."))]) <= 1e-6 * scale_u, c
    for c in journals:
        assert abs(reaction[body.index(c)] - r_full[m.dof(*c.split("."))]) <= 1e-6 * radial, c
    # the coupling reacts the torque (its sign: the pins' forces oppose the rotation)
    assert r_full[m.dof("coupling", "rz")] == pytest.approx(torque, rel=1e-6)


def _point_mass(m, k, J_frame):
    """A point mass m on the spin axis held by an isotropic spring k, in a frame of inertia
    J_frame (so large that the spin stays constant)."""
    Jh = np.array([[0.0, -1.0], [1.0, 0.0]])
    z = np.zeros(2)
    return sb.SpinningBody(coords=["p.ux", "p.uy"], M=m * np.eye(2), K=k * np.eye(2), J0=J_frame, s=z, a=z,
                           Mc=m * np.eye(2), G=m * Jh, grav_q=np.zeros((2, 2)), grav_theta=z,
                           grav_J=np.zeros((2, 2)), static_moment=z, T=np.eye(2), pin_x0={}, model=None)


def _peaks(signal, dt, n_peaks):
    """Frequencies [Hz] of the n_peaks largest spectral peaks (Hann window, zero-padded
    ×16, parabolic interpolation on the log magnitude)."""
    x = (signal - signal.mean()) * np.hanning(len(signal))
    n_fft = 16 * len(x)
    spec = np.abs(np.fft.rfft(x, n_fft))
    idx = [i for i in range(1, len(spec) - 1) if spec[i] > spec[i - 1] and spec[i] >= spec[i + 1]]
    idx = sorted(idx, key=lambda i: -spec[i])[:n_peaks]
    out = []
    for i in idx:
        a, b, c = np.log(spec[i - 1:i + 2])
        out.append((i + 0.5 * (a - c) / (a - 2 * b + c)) / (n_fft * dt))
    return sorted(out)


def test_point_mass_in_the_rotating_frame_whirls_at_omega_n_plus_minus_spin():
    """Textbook (a Jeffcott rotor seen from the rotating frame): an isotropic spring-mass
    has the frequencies |ω_n ± Ω| in the rotating frame, and ω_n alone in the bearing
    frame, where the spin cannot matter. Without the Coriolis term the rotating frame
    would show √(ω_n² − Ω²); with its sign flipped the bearing frame would show ω_n ± 2Ω."""
    m, k = 2.0, 2.0e5
    wn = np.sqrt(k / m)
    spin = 0.3 * wn
    body = _point_mass(m, k, J_frame=1e12)
    y0 = np.array([0.0, 1e-4, 0.0, spin, 0.0, 0.0])
    h = 2 * np.pi / wn / 100
    y = _rk4(sb.free_rhs(body), y0, h, 12000)
    rotating = _peaks(y[:, 1], h, 2)
    assert rotating == pytest.approx(sorted([(wn - spin) / (2 * np.pi), (wn + spin) / (2 * np.pi)]), rel=2e-3)
    x_bearing = np.cos(y[:, 0]) * y[:, 1] - np.sin(y[:, 0]) * y[:, 2]
    spec = np.abs(np.fft.rfft((x_bearing - x_bearing.mean()) * np.hanning(len(x_bearing))))
    f = np.fft.rfftfreq(len(x_bearing), h)
    assert f[np.argmax(spec)] == pytest.approx(wn / (2 * np.pi), rel=5e-3)
    away = np.abs(f - wn / (2 * np.pi)) > 0.1 * spin / (2 * np.pi)
    assert spec[away].max() < 0.02 * spec.max()


def test_energy_of_the_running_body_is_conserved(body):
    """Undamped, unforced, spinning at 1486 rpm under gravity on isotropic journal springs:
    spin + elastic + gravitational energy drifts ≤ 1e-6 over 10 revolutions, while 18 J
    swing between the spin and the elastic field. Dropping the centrifugal terms of θ
    (2θ̇(a + M_c q)ᵀq̇) makes it drift 6e-6."""
    b = _supported(body, 1e8)
    n = b.n
    f = sb.free_rhs(b, g=9.81)
    y0 = np.zeros(2 * n + 2)
    y0[n + 1] = OMEGA
    h = 2e-5
    y = _rk4(f, y0, h, round(10 * 2 * np.pi / OMEGA / h))
    E = np.array([sb.energy(b, s[0], s[n + 1], s[1:n + 1], s[n + 2:], g=9.81) for s in y[::50]])
    spin_ke = 0.5 * b.J0 * y[:, n + 1] ** 2
    assert spin_ke.max() - spin_ke.min() > 1.0          # the exchange the check is about
    assert (E.max() - E.min()) / E[0] <= 1e-6


def _linearised(b, omega, q0):
    """First-order state matrix of the running body about steady spin (ω, q0), written out
    from the Lagrangian by hand (state: δω, δq, δq̇; θ is cyclic)."""
    n = b.n
    A = b.mass_matrix(q0)
    acq = b.a + b.Mc @ q0
    D = np.zeros((n + 1, n + 1))          # velocity terms on (δω, δq̇)
    S = np.zeros((n + 1, n))              # displacement terms on δq
    D[0, 1:] = 2 * omega * acq
    D[1:, 0] = -2 * omega * acq
    D[1:, 1:] = omega * (b.G - b.G.T)
    S[1:, :] = b.K - omega ** 2 * b.Mc
    Ainv = np.linalg.inv(A)
    top = np.hstack([np.zeros((n, 1)), np.zeros((n, n)), np.eye(n)])
    acc = -Ainv @ np.hstack([D[:, :1], S, D[:, 1:]])
    return np.vstack([acc[:1], top, acc[1:]])


def test_free_vibration_of_the_running_body_matches_its_modal_analysis(body):
    """An impulse on the body running at 1486 rpm on journal springs: the frequencies of its
    free vibration in the time domain equal the eigenvalues of the linearisation about
    the steady centrifugal deflection within 0.5 %."""
    b = _supported(body, 1e8)
    n = b.n
    q0 = np.linalg.solve(b.K - OMEGA ** 2 * b.Mc, OMEGA ** 2 * b.a)
    lam = np.linalg.eigvals(_linearised(b, OMEGA, q0))
    modal_hz = np.sort(np.abs(lam.imag[lam.imag > 1.0])) / (2 * np.pi)
    y0 = np.zeros(2 * n + 2)
    y0[1:n + 1], y0[n + 1] = q0, OMEGA
    rng = np.random.default_rng(3)
    y0[n + 2:] = 1e-3 * rng.standard_normal(n)          # the impulse: velocities on every coordinate
    h = 2e-5
    y = _rk4(sb.free_rhs(b), y0, h, 15000)
    signal = y[:, 1 + b.index("pin_1.ux")] + y[:, 1 + b.index("journal_3.uy")]
    for f_td in _peaks(signal, h, 4):
        nearest = modal_hz[np.argmin(np.abs(modal_hz - f_td))]
        assert f_td == pytest.approx(nearest, rel=5e-3)
