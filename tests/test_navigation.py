"""The navigation filter against independent truths: Farrenkopf's steady state, the normalised estimation error
squared over dispersed samples, bias convergence and an outage, and the sensors' statistics.

The harness drives the sensor kernel and the filter kernel directly (no MuJoCo): the truth is a body turning at
a constant rate, q(t) = q₀ ⊗ exp(ω t), written with scipy's rotations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from sat_model.params import Gyro, Sensors, StarTracker
from sat_model.sensors import SensorSuite, sense_into
from scenarios.attitude.navigation import MEKF, NAV_SIGNALS, farrenkopf, mekf_kernel

ARCSEC = math.pi / 180.0 / 3600.0
DEG_H = math.pi / 180.0 / 3600.0  # 1 °/h in rad/s
FLIGHT = dict(cross_boresight_std=5 * ARCSEC, about_boresight_std=40 * ARCSEC, period=0.1, latency=0.02)
FLIGHT_GYRO = dict(angle_random_walk=1.45e-6, rate_random_walk=1e-9, initial_bias_max=1.0 * DEG_H)


def _scalar_first(r: Rotation) -> np.ndarray:
    return np.roll(r.as_quat(), 1, axis=-1)


def _rot(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(np.roll(q, -1, axis=-1))


class Run:
    """What the harness recorded at the chosen steps: t, the attitude error δθ (rad, B̂ frame: q = q̂ ⊗ δq(δθ)),
    the bias error, the filter's covariance diagonal, and the full error state and covariance."""

    def __init__(self):
        self.t, self.dtheta, self.dbias, self.P = [], [], [], []

    def add(self, t, dtheta, dbias, P):
        self.t.append(t)
        self.dtheta.append(dtheta)
        self.dbias.append(dbias)
        self.P.append(P)

    def arrays(self):
        return (np.array(self.t), np.array(self.dtheta), np.array(self.dbias), np.array(self.P))


def simulate(st: dict, gyro: dict, *, n: int, t_end: float, dt: float, rates: np.ndarray | None = None,
             swing: float = 0.0, record_every: int = 1, bias_std: float = 1.0 * DEG_H / math.sqrt(3.0), seed: int = 0):
    """n satellites turning at ω(t) = ``rates`` (n, 3) · cos(``swing`` · t) rad/s (about a fixed axis each, so
    q(t) = q₀ ⊗ exp(rates · sin(swing t)/swing)) through the star tracker, the gyro and the MEKF."""
    sensors = [Sensors(StarTracker(**st), Gyro(**gyro), seed=seed) for _ in range(n)]
    suite = SensorSuite(sensors, streams=range(n))
    sched = suite.schedule(dt)
    rng = np.random.default_rng(seed + 1000)
    r0 = Rotation.random(n, random_state=rng)
    w = np.zeros((n, 3)) if rates is None else np.asarray(rates, dtype=float)
    R = np.einsum("nij,njk->nik", suite.st_f.reshape(n, 3, 3), suite.st_f.reshape(n, 3, 3))
    nav = MEKF(R, suite.gyro_f[:, 0], suite.gyro_f[:, 1], bias_std, int(sched[:, 1].max()))
    x, sens = nav.initial_state(n), suite.initial_state()
    iq, iv = np.arange(4 * n).reshape(n, 4), np.arange(3 * n).reshape(n, 3)
    no_wheels = np.zeros((n, 0), dtype=np.int64)
    q_st, info, w_meas, ws = np.zeros((n, 4)), np.zeros((n, 2)), np.zeros((n, 3)), np.zeros((n, 0))
    q_true, w_true = np.zeros((n, 4)), np.zeros((n, 3))
    est = (np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 0)))
    sig = np.zeros((n, NAV_SIGNALS.size))
    steps = round(t_end / dt) + 1
    run = Run()
    noise = suite.block(1024)
    for k in range(steps):
        if k and k % 1024 == 0:
            noise = suite.block(1024)
        t = k * dt
        turned, w_now = (w * t, w) if swing == 0.0 else (w * math.sin(swing * t) / swing, w * math.cos(swing * t))
        r_now = r0 * Rotation.from_rotvec(turned)
        qpos = _scalar_first(r_now).ravel()
        sense_into(k, dt, qpos, w_now.ravel(), iq, iv, no_wheels, suite.st_f, sched, suite.outages, suite.gyro_f,
                   suite.bias_steps, noise[k % 1024], sens, q_st, info, w_meas, ws, q_true, w_true)
        mekf_kernel(t, dt, (q_st, info, w_meas, ws, q_true, w_true), nav.params, x, est, sig)
        if k % record_every == 0:
            dtheta = (_rot(x[:, 0:4]).inv() * r_now).as_rotvec()
            run.add(t, dtheta, sens[:, 0:3] - x[:, 4:7], x[:, 7:43].reshape(n, 6, 6).copy())
    return run.arrays()


def test_farrenkopf_is_the_steady_state_of_the_discrete_riccati_equation():
    """The closed form against scipy's DARE solver for the single-axis filter, over four decades of noise."""
    for sn, sv, su, dt in [(2.4e-5, 1.45e-6, 1e-9, 0.1), (1.9e-4, 1.45e-6, 1e-9, 0.1), (1e-4, 1e-5, 1e-7, 1.0),
                           (1e-5, 1e-4, 1e-6, 0.5), (1e-3, 1e-7, 1e-10, 0.2)]:
        pre, post = farrenkopf(sn, sv, su, dt)
        F = np.array([[1.0, -dt], [0.0, 1.0]])
        Q = np.array([[sv**2 * dt + su**2 * dt**3 / 3, -(su**2) * dt**2 / 2], [-(su**2) * dt**2 / 2, su**2 * dt]])
        P = scipy.linalg.solve_discrete_are(F.T, np.array([[1.0], [0.0]]), Q, np.array([[sn**2]]))
        assert abs(pre / P[0, 0] - 1) < 1e-7  # (the solver's own accuracy on the worst-conditioned case: 7e-9)
        assert abs(post / (P[0, 0] * sn**2 / (P[0, 0] + sn**2)) - 1) < 1e-7


def test_the_steady_state_attitude_error_equals_farrenkopf():
    """100 satellites at rest, a 10″ star tracker at 10 Hz, a tactical gyro, the filter propagating at 20 Hz:
    after convergence the filter's own variance and the variance of its true error across satellites, axes and
    time equal Farrenkopf's analytic steady state, just after the updates (P⁺) and just before them (P⁻)."""
    sn, sv, su = 10 * ARCSEC, 1e-5, 1e-8
    st = dict(cross_boresight_std=sn, about_boresight_std=sn, period=0.1)
    t, dth, _, P = simulate(st, dict(angle_random_walk=sv, rate_random_walk=su), n=100, t_end=300.0, dt=0.05,
                            bias_std=1e-6)
    pre, post = farrenkopf(sn, sv, su, 0.1)
    steady = t >= 150.0
    k = np.round(t / 0.05).astype(int)
    after = steady & (k % 2 == 0)  # the update steps
    before = steady & (k % 2 == 1)  # the step before an update, propagated 0.05 s: P⁻ less 0.05 s of noise
    pre_less = pre - sv**2 * 0.05
    diag = np.einsum("tnii->tni", P[:, :, :3, :3])
    assert np.allclose(diag[after], post, rtol=1e-3) and np.allclose(diag[before], pre_less, rtol=1e-3)
    var_after = np.mean(dth[after] ** 2)
    var_before = np.mean(dth[before] ** 2)
    assert abs(var_after / post - 1) < 0.05, (var_after, post)
    assert abs(var_before / pre_less - 1) < 0.05, (var_before, pre_less)


@pytest.fixture(scope="module")
def dispersed():
    """120 satellites with the flight-grade sensors (latency included), initial biases uniform in ±1 °/h, each
    turning at its own rate up to 0.02 rad/s."""
    rates = np.random.default_rng(3).uniform(-0.02, 0.02, (120, 3))
    return simulate(FLIGHT, FLIGHT_GYRO, n=120, t_end=100.0, dt=0.01, rates=rates, record_every=10, seed=11)


def test_the_filter_is_consistent_over_dispersed_samples(dispersed):
    """The normalised estimation error squared δxᵀ P⁻¹ δx (6 states) averaged over 120 satellites lies in the 95 %
    χ² band at every one of 10 times from 10 s to 100 s, and its average over the whole run is near 6."""
    t, dth, dbias, P = dispersed
    n = dth.shape[1]
    dx = np.concatenate([dth, dbias], axis=2)
    nees = np.einsum("tni,tni->tn", dx, np.linalg.solve(P, dx[..., None])[..., 0])
    lo, hi = chi2.ppf([0.025, 0.975], 6 * n) / n
    for tc in np.arange(10.0, 101.0, 10.0):
        i = int(np.argmin(np.abs(t - tc)))
        assert lo <= nees[i].mean() <= hi, (tc, nees[i].mean(), lo, hi)
    assert abs(nees[t >= 5.0].mean() / 6.0 - 1) < 0.05


def test_the_bias_converges(dispersed):
    """From biases up to 1 °/h (0.58 °/h RMS) the RMS bias error falls below 0.1 °/h after 60 s, as the filter's
    own σ_β says (within 20 %), and inside its 3σ."""
    t, _, dbias, P = dispersed
    late = t >= 60.0
    sb = np.sqrt(np.einsum("tnii->tni", P[:, :, 3:, 3:]))
    rms = np.sqrt(np.mean(dbias[late] ** 2))
    assert rms < 0.1 * DEG_H
    assert abs(rms / np.sqrt(np.mean(sb[late] ** 2)) - 1) < 0.2
    assert np.mean(np.abs(dbias[late]) > 3 * sb[late]) < 0.01
    assert np.max(np.abs(dbias[0])) > 0.5 * DEG_H  # it did have something to converge from


def test_an_outage_grows_the_error_as_the_gyro_predicts_and_the_filter_recovers():
    """No star-tracker sample in [60, 70) s: the attitude variance grows by the gyro's angle random walk over the
    outage (σ_v² · 10 s, the bias being known by then), the errors stay inside 3σ, and 5 s after the outage the
    variance is back to its level before."""
    st = dict(FLIGHT, outages=((60.0, 70.0),))
    t, dth, _, P = simulate(st, FLIGHT_GYRO, n=30, t_end=90.0, dt=0.01, rates=np.full((30, 3), 0.005),
                            record_every=1, seed=5)
    diag = np.einsum("tnii->tni", P[:, :, :3, :3])
    i0 = int(np.argmin(np.abs(t - 59.98)))  # the last step before the outage (after the update at 59.9 s + latency)
    i1 = int(np.argmin(np.abs(t - 70.01)))  # the last step before the first sample after it is delivered
    grown = diag[i1] - diag[i0]
    expect = FLIGHT_GYRO["angle_random_walk"] ** 2 * (t[i1] - t[i0])
    assert np.allclose(grown, expect, rtol=0.1), (grown.mean(), expect)
    i2 = int(np.argmin(np.abs(t - 75.0)))
    assert np.all(diag[i2] < 1.2 * diag[int(np.argmin(np.abs(t - 55.0)))])
    sd = np.sqrt(diag[t >= 5.0])
    assert np.mean(np.abs(dth[t >= 5.0]) > 3 * sd) < 0.01


def test_a_late_sample_is_applied_at_its_time_stamp():
    """With 50 ms of latency the filter's error is as small as with none (the late sample is applied at its time
    and the gyro samples since are run again), on bodies whose rate swings between ±0.05 rad/s: same noise, the
    two runs' errors after convergence within 5 %."""
    rates = np.random.default_rng(8).normal(0.0, 0.03, (40, 3))
    common = dict(n=40, t_end=60.0, dt=0.01, rates=rates, swing=0.5, record_every=10, seed=9)
    t, a, _, _ = simulate(dict(FLIGHT, latency=0.0), FLIGHT_GYRO, **common)
    _, b, _, _ = simulate(dict(FLIGHT, latency=0.05), FLIGHT_GYRO, **common)
    late = t >= 20.0
    ra, rb = np.sqrt(np.mean(a[late] ** 2)), np.sqrt(np.mean(b[late] ** 2))
    assert abs(rb / ra - 1) < 0.05, (ra, rb)


# ----------------------------------------------------------------------------------------- the sensors
def test_star_tracker_samples_on_time_with_its_covariance_and_latency():
    """Samples every 0.1 s, delivered 0.03 s later with their time stamp, none in the outage; the noise
    covariance about B is R = σ_c²(I − bbᵀ) + σ_a² bbᵀ for an oblique boresight."""
    b = np.array([1.0, 2.0, 2.0]) / 3.0
    st = StarTracker(boresight_B=tuple(b), cross_boresight_std=1e-4, about_boresight_std=8e-4, period=0.1,
                     latency=0.03, outages=((1.0, 1.5),))
    n, dt = 400, 0.01
    suite = SensorSuite([Sensors(st, Gyro(), seed=1)] * n, streams=range(n))
    sched = suite.schedule(dt)
    r0 = Rotation.random(n, random_state=np.random.default_rng(2))
    qpos = _scalar_first(r0).ravel()
    sens = suite.initial_state()
    q_st, info = np.zeros((n, 4)), np.zeros((n, 2))
    out = [np.zeros((n, 3)), np.zeros((n, 0)), np.zeros((n, 4)), np.zeros((n, 3))]
    stamps, errors = [], []
    noise = suite.block(300)
    for k in range(300):
        sense_into(k, dt, qpos, np.zeros(3 * n), np.arange(4 * n).reshape(n, 4), np.arange(3 * n).reshape(n, 3),
                   np.zeros((n, 0), dtype=np.int64), suite.st_f, sched, suite.outages, suite.gyro_f, suite.bias_steps,
                   noise[k], sens, q_st, info, *out)
        if info[0, 0]:
            stamps.append((k * dt, info[0, 1]))
            errors.append((r0.inv() * _rot(q_st)).as_rotvec())
    got = np.array(stamps)
    expect_taken = [0.0] + [round(0.1 * i, 10) for i in range(1, 30)
                            if not 1.0 <= 0.1 * i < 1.5 and 0.1 * i + 0.03 < 2.995]
    assert np.allclose(got[:, 1], expect_taken)
    assert np.allclose(got[1:, 0] - got[1:, 1], 0.03) and got[0, 0] == 0.0  # the acquisition sample at once
    e = np.concatenate(errors)
    R = 1e-8 * (np.eye(3) - np.outer(b, b)) + 64e-8 * np.outer(b, b)
    assert np.allclose(np.cov(e.T), R, atol=0.05 * 64e-8)


def test_gyro_noise_bias_walk_and_integration():
    """At rest the gyro's samples scatter by (σ_v²/Δt + σ_u²Δt/12)^{1/2} about the bias, whose increments scatter
    by σ_u Δt^{1/2}; turning without noise, it reports exactly the mean rate over each sample."""
    n, dt, sv, su = 500, 0.01, 1e-5, 1e-6
    suite = SensorSuite([Sensors(StarTracker(period=dt), Gyro(angle_random_walk=sv, rate_random_walk=su), seed=3)] * n,
                        streams=range(n))
    sens, outs = suite.initial_state(), [np.zeros((n, 4)), np.zeros((n, 2)), np.zeros((n, 3)), np.zeros((n, 0)),
                                         np.zeros((n, 4)), np.zeros((n, 3))]
    qpos = np.tile([1.0, 0.0, 0.0, 0.0], n)
    args = (np.arange(4 * n).reshape(n, 4), np.arange(3 * n).reshape(n, 3), np.zeros((n, 0), dtype=np.int64),
            suite.st_f, suite.schedule(dt), suite.outages, suite.gyro_f, suite.bias_steps)
    noise = suite.block(200)
    w, b = [], []
    for k in range(200):
        b_before = sens[:, 0:3].copy()
        sense_into(k, dt, qpos, np.zeros(3 * n), *args, noise[k], sens, *outs)
        if k:
            w.append(outs[2] - 0.5 * (b_before + sens[:, 0:3]))
            b.append(sens[:, 0:3] - b_before)
    assert abs(np.std(w) / math.sqrt(sv**2 / dt + su**2 * dt / 12) - 1) < 0.02
    assert abs(np.std(b) / (su * math.sqrt(dt)) - 1) < 0.02
    # turning at a varying rate, noise-free: ω̃_k = rotation vector of q(t_{k−1})⁻¹ q(t_k) / Δt
    quiet = SensorSuite([Sensors(StarTracker(period=dt), Gyro(), seed=3)], streams=[0])
    s1, o1 = quiet.initial_state(), [np.zeros((1, 4)), np.zeros((1, 2)), np.zeros((1, 3)), np.zeros((1, 0)),
                                     np.zeros((1, 4)), np.zeros((1, 3))]
    a1 = (np.arange(4).reshape(1, 4), np.arange(3).reshape(1, 3), np.zeros((1, 0), dtype=np.int64), quiet.st_f,
          quiet.schedule(dt), quiet.outages, quiet.gyro_f, quiet.bias_steps)
    turns = [Rotation.from_rotvec([0.3 * (k * dt) ** 2, 0.1 * k * dt, 0.0]) for k in range(3)]
    for k, r in enumerate(turns):
        sense_into(k, dt, _scalar_first(r), np.zeros(3), *a1, np.zeros((1, 9)), s1, *o1)
        if k:
            assert np.allclose(o1[2][0], (turns[k - 1].inv() * r).as_rotvec() / dt, atol=1e-14)
