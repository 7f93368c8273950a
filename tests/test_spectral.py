"""Spectral statistics (app.engine.spectral) against independent references.

References: the state-space FRF ``C (sI - A)^-1 B + D``, the continuous Lyapunov equation for
a white road velocity (w = 2), dense 20,000-point Simpson integrals, and long time-domain
simulations of the batched simulator on ISO 8608 road realizations.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from numpy.typing import NDArray
from scipy.integrate import simpson

from app.engine import spectral as sp
from app.engine.iso2631 import wk, wk_state_space
from app.engine.quarter_car import OUTPUTS, PAPER_NOMINAL, QuarterCarParams
from app.engine.road import iso8608_band_variance, iso8608_psd, iso8608_scale, unit_iso8608_height
from app.engine.simulate import simulate

G = 9.81
PAPER: dict[str, Any] = {f"model.{k}": v for k, v in PAPER_NOMINAL.items()} | {
    "model.g": G,
    "road.G0": 256e-6,
    "road.n0": 0.1,
    "road.w": 2.0,
    "road.velocity": 20.0,
}
PAPER_ROAD = sp.SpectralRoad((0.011, 2.99), 10.0)


def random_params(rng: np.random.Generator, B: int) -> dict[str, Any]:
    """Typical ranges (damping ratios 0.04-1.2)."""
    return {
        "model.m1": rng.uniform(200.0, 500.0, B),
        "model.m2": rng.uniform(20.0, 60.0, B),
        "model.k1": rng.uniform(1.0e4, 5.0e4, B),
        "model.c1": rng.uniform(300.0, 5000.0, B),
        "model.k2": rng.uniform(1.0e5, 3.0e5, B),
        "model.g": G,
        "road.G0": rng.uniform(16e-6, 4096e-6, B),
        "road.n0": 0.1,
        "road.w": rng.uniform(1.5, 2.5, B),
        "road.velocity": rng.uniform(5.0, 40.0, B),
    }


def state_space_frf(P: dict[str, Any], f: NDArray[np.float64]) -> NDArray[np.complex128]:
    """(B, 4, F) FRFs of QuarterCarParams.state_space()."""
    qp = QuarterCarParams.from_values(**{k[6:]: P[k] for k in sp.PARAMETERS[:5]})
    A, Bu, C, D = qp.state_space()
    s = 2j * np.pi * f
    eye = np.eye(4)
    M = s[None, :, None, None] * eye - A[:, None]
    x = np.linalg.solve(M, np.broadcast_to(Bu[:, None, :, None], (*M.shape[:-1], 1)))[..., 0]
    y = np.einsum("boi,bfi->bof", C, x) + D[:, :, None]
    return np.asarray(y)


# --------------------------------------------------------------------------- FRF and road PSD
def test_frf_equals_state_space() -> None:
    rng = np.random.default_rng(3)
    P = random_params(rng, 16)
    f = np.geomspace(0.05, 200.0, 301)
    ref = state_space_frf(P, f)
    got = sp.frf(P, OUTPUTS, f)
    g2 = sp.gain_squared(P, OUTPUTS, f)
    for o, name in enumerate(OUTPUTS):
        np.testing.assert_allclose(got[name], ref[:, o], rtol=1e-9, atol=0)
        np.testing.assert_allclose(g2[name], np.abs(ref[:, o]) ** 2, rtol=1e-9)


def test_road_psd_band_and_scaling() -> None:
    v = 20.0
    P = PAPER | {"road.w": np.array([1.7, 2.0, 2.6]), "road.velocity": v}
    f = np.array([0.1, 0.22, 1.0, 30.0, 59.8, 60.0])
    g = sp.road_psd(P, PAPER_ROAD, f)
    for b, w in enumerate([1.7, 2.0, 2.6]):
        exp = iso8608_psd(f / v, 256e-6, 0.1, w) / v
        exp[(f < 0.011 * v) | (f > 2.99 * v)] = 0.0
        np.testing.assert_allclose(g[b], exp, rtol=1e-13)
    # the quadrature grid integrates the road PSD to the band variance
    ff, ww = sp.frequency_grid(P, PAPER_ROAD)
    var = np.sum(sp.road_psd(P, PAPER_ROAD, ff) * ww, axis=1)
    for b, w in enumerate([1.7, 2.0, 2.6]):
        exact = iso8608_band_variance(256e-6, 0.1, w, PAPER_ROAD.band)
        assert var[b] == pytest.approx(exact, rel=1e-10)


# --------------------------------------------------------------------------- w = 2: Lyapunov
def lyapunov_std(P: dict[str, float]) -> dict[str, float]:
    """Stationary std of the outputs for a white road velocity (w = 2, infinite band).

    Relative coordinates ``x = [z1 - xi, z2 - xi, z1', z2']`` driven by ``w = xi'``, white
    with one-sided PSD ``(2 pi f)^2 G_xi(f) = 4 pi^2 G0 n0^2 v`` [m^2/s^2/Hz], i.e. the
    two-sided intensity ``q = 2 pi^2 G0 n0^2 v``: ``A X + X A^T + q b b^T = 0``.
    """
    m1, m2, k1, c1, k2 = (P[f"model.{n}"] for n in ("m1", "m2", "k1", "c1", "k2"))
    A = np.array(
        [
            [0, 0, 1, 0],
            [0, 0, 0, 1],
            [-k1 / m1, k1 / m1, -c1 / m1, c1 / m1],
            [k1 / m2, -(k1 + k2) / m2, c1 / m2, -c1 / m2],
        ]
    )
    b = np.array([-1.0, -1.0, 0.0, 0.0])
    q = 2 * np.pi**2 * P["road.G0"] * P["road.n0"] ** 2 * P["road.velocity"]
    X = scipy.linalg.solve_continuous_lyapunov(A, -q * np.outer(b, b))
    C = {
        "acceleration": A[2],
        "tire_force": np.array([0.0, -k2, 0.0, 0.0]),
        "working_space": np.array([1.0, -1.0, 0.0, 0.0]),
        "road_holding": np.array([0.0, 1.0, 0.0, 0.0]),
    }
    return {n: float(np.sqrt(c @ X @ c)) for n, c in C.items()}


@pytest.mark.parametrize("case", range(4))
def test_white_velocity_rms_equals_lyapunov(case: int) -> None:
    rng = np.random.default_rng(100 + case)
    P = dict(PAPER)
    if case:
        P |= {k: float(v[0]) for k, v in random_params(rng, 1).items() if np.ndim(v)}
    P["road.w"] = 2.0
    road = sp.SpectralRoad((1e-7, 1e4), 10.0)  # wide band: the tails are < 1e-5 relative
    got = sp.spectral_statistics(P, road, OUTPUTS, ["rms"], points=8)
    ref = lyapunov_std(P)
    for name in OUTPUTS:
        assert got[name]["rms"][0] == pytest.approx(ref[name], rel=1e-3), name
        # measured: well below the 0.1 % required
        assert abs(got[name]["rms"][0] / ref[name] - 1) < 1e-4, name


# --------------------------------------------------------------------------- grid accuracy
def dense_statistics(
    P: dict[str, Any], road: sp.SpectralRoad, n: int = 20_000
) -> dict[str, dict[str, NDArray[np.float64]]]:
    """All statistics from composite Simpson on ``n`` points in ln f, formulas written anew."""
    B = max(np.size(v) for v in P.values())
    v = np.broadcast_to(np.asarray(P["road.velocity"], dtype=float), (B,))
    u = np.linspace(np.log(road.band[0] * v), np.log(road.band[1] * v), n + 1, axis=1)
    f = np.exp(u)
    psd = sp.response_psd(P, road, OUTPUTS, f)
    psd["weighted"] = psd["acceleration"] * np.abs(wk(f)) ** 2
    mom = {k: (simpson(s * f, x=u, axis=1), simpson(s * f**3, x=u, axis=1)) for k, s in psd.items()}
    L = (np.asarray(P["model.m1"]) + np.asarray(P["model.m2"])) * np.asarray(P["model.g"])
    out: dict[str, dict[str, NDArray[np.float64]]] = {}
    for name in OUTPUTS:
        m0, m2 = mom[name]
        sig = np.sqrt(m0)
        nuT = np.maximum(2 * np.sqrt(m2 / m0) * road.duration, math.e)
        r = np.sqrt(2 * np.log(nuT))
        st = {"rms": sig, "expected_peak": sig * (r + 0.5772156649015329 / r)}
        if name == "acceleration":
            st["weighted_rms"] = np.sqrt(mom["weighted"][0])
        if name == "tire_force":
            st["dlc"] = sig / L
            st["lift_off_rate"] = np.sqrt(m2 / m0) * np.exp(-(L**2) / (2 * m0))
        out[name] = st
    return out


@pytest.mark.parametrize(
    "band,duration", [((0.01, 3.0), 10.0), ((0.011, 2.99), 600.0), ((0.05, 10.0), 1.0)]
)
def test_grid_within_0p1_percent_of_dense_integral(
    band: tuple[float, float], duration: float
) -> None:
    rng = np.random.default_rng(int(band[1] * 100))
    P = random_params(rng, 100)
    for k, val in PAPER.items():  # row 0: the paper case
        if np.ndim(P[k]):
            P[k][0] = val
    # rough roads too, so that the lift-off rate is not negligible in some rows
    P["road.G0"][1:40] = rng.uniform(0.01, 0.1, 39)
    road = sp.SpectralRoad(band, duration)
    got = sp.spectral_statistics(P, road)
    ref = dense_statistics(P, road)
    L = (P["model.m1"] + P["model.m2"]) * G
    worst = 0.0
    for name in OUTPUTS:
        assert set(got[name]) == set(sp.applicable_statistics(name))
        for stat, r in ref[name].items():
            err = np.abs(got[name][stat] / r - 1)
            if stat == "lift_off_rate":
                # relative error ~ (L^2 / 2 m0) x that of m0: checked where the rate is at
                # least 1e-3 of the zero-level rate (the practically relevant rates)
                err = err[(L / r) ** 0 * (L**2 / (2 * ref[name]["rms"] ** 2)) <= 6.9]
                assert err.size >= 10
            assert np.max(err) <= 1e-3, (name, stat, np.max(err))
            worst = max(worst, float(np.max(err)))
    assert worst < 5e-4  # measured ~1e-4


def test_more_points_converge() -> None:
    P = random_params(np.random.default_rng(9), 50)
    ref = dense_statistics(P, PAPER_ROAD)
    errs = []
    for pts in (3, 5, 8):
        got = sp.spectral_statistics(P, PAPER_ROAD, ["acceleration"], ["rms"], points=pts)
        errs.append(np.max(np.abs(got["acceleration"]["rms"] / ref["acceleration"]["rms"] - 1)))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-5


def test_api_contract_and_validation() -> None:
    P = random_params(np.random.default_rng(1), 700)  # > one 512-row chunk
    res = sp.spectral_statistics(P, PAPER_ROAD, ["tire_force", "acceleration"], ["rms", "dlc"])
    assert list(res) == ["tire_force", "acceleration"]
    assert list(res["tire_force"]) == ["rms", "dlc"] and list(res["acceleration"]) == ["rms"]
    assert res["tire_force"]["rms"].shape == (700,)
    # chunked evaluation = row by row
    one = sp.spectral_statistics(
        {k: (v[[650]] if np.ndim(v) else v) for k, v in P.items()}, PAPER_ROAD
    )
    assert one["tire_force"]["rms"][0] == pytest.approx(res["tire_force"]["rms"][650], rel=1e-14)
    # statistics scale as sqrt(G0) (rms) and do not depend on g except dlc / lift-off
    res2 = sp.spectral_statistics(P | {"road.G0": 4 * P["road.G0"]}, PAPER_ROAD, ["working_space"])
    res1 = sp.spectral_statistics(P, PAPER_ROAD, ["working_space"])
    np.testing.assert_allclose(
        res2["working_space"]["rms"], 2 * res1["working_space"]["rms"], rtol=1e-13
    )
    with pytest.raises(ValueError, match="unknown statistic"):
        sp.spectral_statistics(P, PAPER_ROAD, statistics=["max"])
    with pytest.raises(ValueError, match="unknown output"):
        sp.spectral_statistics(P, PAPER_ROAD, ["speed"])
    with pytest.raises(ValueError, match="missing"):
        sp.spectral_statistics({"model.m1": 1.0}, PAPER_ROAD)
    with pytest.raises(ValueError):
        sp.SpectralRoad((3.0, 0.01), 10.0)
    # Davenport's floor for few crossings
    assert sp.davenport_peak_factor(1.0) == pytest.approx(
        math.sqrt(2) + 0.5772156649015329 / math.sqrt(2)
    )
    assert np.all(np.diff(sp.davenport_peak_factor(np.geomspace(0.1, 1e6, 50))) >= 0)


# --------------------------------------------------------------------------- time domain
def periodic_road(
    seed: int,
    velocity: float,
    dt: float,
    duration: float,
    harmonics: int,
    band: tuple[float, float],
) -> NDArray[np.float64]:
    """Unit ISO 8608 (w = 2) realization of app.engine.road; the record is a whole period."""
    return unit_iso8608_height(2.0, band, harmonics, seed, velocity, dt, duration)


def test_long_simulation_rms_and_weighted_rms() -> None:
    # band 0.01..3 cycle/m at 20 m/s with 600 harmonics: lines every 0.1 Hz from 0.25 Hz, so
    # the 600 s record holds whole periods of every harmonic (no leakage between them)
    band, v, dt, T, H = (0.01, 3.0), 20.0, 2e-3, 600.0, 600
    rng = np.random.default_rng(5)
    P = random_params(rng, 8)
    for k, val in PAPER.items():
        if np.ndim(P[k]):
            P[k][0] = val
    P["road.velocity"], P["road.w"], P["road.n0"] = v, 2.0, 0.1
    G0 = P["road.G0"]
    unit = periodic_road(11, v, dt, T, H, band)
    qp = QuarterCarParams.from_values(**{k[6:]: P[k] for k in sp.PARAMETERS[:5]})
    scale = np.array([iso8608_scale(g, 0.1, 2.0) for g in G0])
    res = simulate(qp, unit, dt, road_scale=scale, weighted_rms=True)
    spec = sp.spectral_statistics(P, sp.SpectralRoad(band, T))
    assert res.weighted_rms is not None
    for name in OUTPUTS:
        np.testing.assert_allclose(res.rms[name], spec[name]["rms"], rtol=0.02, err_msg=name)
    np.testing.assert_allclose(
        res.weighted_rms["acceleration"], spec["acceleration"]["weighted_rms"], rtol=0.02
    )
    # measured agreement is much closer (FOH of the road at 500 Hz, midpoint harmonics)
    np.testing.assert_allclose(res.rms["acceleration"], spec["acceleration"]["rms"], rtol=5e-3)
    np.testing.assert_allclose(
        res.weighted_rms["acceleration"], spec["acceleration"]["weighted_rms"], rtol=5e-3
    )


def test_expected_peak_against_simulated_maxima() -> None:
    # mean of max|y| over 64 independent 30 s realizations vs Davenport's formula. Measured:
    # the simulated mean is 5-6 % below Davenport (Monte Carlo standard error ~1 %): the
    # formula is asymptotic in nu*T (here ~ 100-500), the maxima are taken on 2 ms samples
    # and the first seconds include the start from rest. Tolerance 8 %.
    band, v, dt, T, H = (0.01, 3.0), 20.0, 2e-3, 30.0, 400
    seeds = 64
    rows = np.stack([periodic_road(s, v, dt, T, H, band) for s in range(seeds)])
    qp = QuarterCarParams.from_values(**{k: np.full(seeds, x) for k, x in PAPER_NOMINAL.items()})
    scale = iso8608_scale(256e-6, 0.1, 2.0)
    res = simulate(qp, rows * scale, dt, road_index=np.arange(seeds))
    spec = sp.spectral_statistics(PAPER, sp.SpectralRoad(band, T), statistics=["expected_peak"])
    for name in OUTPUTS:
        peak = np.maximum(res.maximum[name], -res.minimum[name])
        mc = float(np.mean(peak))
        assert mc == pytest.approx(spec[name]["expected_peak"][0], rel=0.08), name
        assert mc < spec[name]["expected_peak"][0], name


@pytest.mark.parametrize("duration", [60.0, 600.0, 3600.0])
def test_expected_peak_is_davenports_asymptote_of_the_poisson_maximum(duration: float) -> None:
    # Independent route: with up- and down-crossings of +-a as a Poisson stream of rate
    # nu exp(-a^2 / 2 m0), P(max|y| < a) = exp(-nu T exp(-a^2 / 2 m0)), and
    # E[max|y|] = int_0^inf (1 - P) da by quadrature; Davenport's formula is its asymptotic
    # expansion (error O(1 / (ln nu T)^1.5)): within 2.5 % for nu T >= 100.
    road = sp.SpectralRoad((0.011, 2.99), duration)
    P = random_params(np.random.default_rng(8), 20)
    dense = dense_statistics(P, road)
    got = sp.spectral_statistics(P, road, statistics=["rms", "expected_peak"])
    v = P["road.velocity"]
    u = np.linspace(np.log(0.011 * v), np.log(2.99 * v), 20_001, axis=1)
    f = np.exp(u)
    psd = sp.response_psd(P, road, OUTPUTS, f)
    for name in OUTPUTS:
        m0 = simpson(psd[name] * f, x=u, axis=1)
        m2 = simpson(psd[name] * f**3, x=u, axis=1)
        nuT = 2 * np.sqrt(m2 / m0) * duration
        assert np.all(nuT >= 100)
        a = np.linspace(0.0, 12.0, 24_001)[None, :] * np.sqrt(m0)[:, None]
        prob = np.exp(-nuT[:, None] * np.exp(-(a**2) / (2 * m0[:, None])))
        emax = simpson(1.0 - prob, x=a, axis=1)
        np.testing.assert_allclose(got[name]["expected_peak"], emax, rtol=0.025, err_msg=name)
        np.testing.assert_allclose(
            got[name]["expected_peak"], dense[name]["expected_peak"], rtol=1e-3, err_msg=name
        )


def test_lift_off_rate_against_counted_down_crossings() -> None:
    # a rough road (class E/F) at 20 m/s: L / sigma_F ~ 2.2, ~0.5 lift-offs per second
    band, v, dt, T, H = (0.01, 3.0), 20.0, 1e-3, 600.0, 600
    P = dict(PAPER)
    P["road.G0"] = 1.0
    sig1 = sp.spectral_statistics(P, sp.SpectralRoad(band, T), ["tire_force"], ["rms"])
    L = (PAPER["model.m1"] + PAPER["model.m2"]) * G
    P["road.G0"] = (L / 2.2 / sig1["tire_force"]["rms"][0]) ** 2
    spec = sp.spectral_statistics(P, sp.SpectralRoad(band, T), ["tire_force"])
    rate = spec["tire_force"]["lift_off_rate"][0]
    unit = periodic_road(21, v, dt, T, H, band)
    qp = QuarterCarParams.from_values(**PAPER_NOMINAL)
    res = simulate(
        qp, unit, dt, road_scale=[iso8608_scale(P["road.G0"], 0.1, 2.0)], outputs=["tire_force"],
        histories=True,
    )  # fmt: skip
    assert res.histories is not None
    F = res.histories["tire_force"][0]
    count = int(np.count_nonzero((F[:-1] > -L) & (F[1:] <= -L)))
    assert count > 150
    # Poisson-like counting error ~ 1/sqrt(count) ~ 5-8 %, crossings cluster a little: 20 %
    assert count / T == pytest.approx(rate, rel=0.2)
    # and the zero down-crossing rate sqrt(m2/m0) (same moments) within 5 %
    zero = int(np.count_nonzero((F[:-1] > 0) & (F[1:] <= 0)))
    assert zero / T == pytest.approx(rate / math.exp(-(2.2**2) / 2), rel=0.05)


def test_weighted_rms_kernel_matches_lsim_of_the_augmented_system() -> None:
    # the 12-state vehicle + W_k system built here and integrated by scipy.signal.lsim (its own
    # exact FOH); its weighted acceleration's RMS against the simulator's
    rng = np.random.default_rng(4)
    P = random_params(rng, 3)
    qp = QuarterCarParams.from_values(**{k[6:]: P[k] for k in sp.PARAMETERS[:5]})
    dt, T = 1e-3, 3.0
    u = periodic_road(2, 15.0, dt, T, 300, (0.01, 3.0)) * iso8608_scale(1e-3, 0.1, 2.0)
    res = simulate(qp, u, dt, weighted_rms=True, threads=1)
    A, Bu, C, _ = qp.state_space()
    Aw, Bw, Cw, _ = wk_state_space()
    t = np.arange(u.size) * dt
    assert res.weighted_rms is not None
    for b in range(3):
        Aa = np.zeros((12, 12))
        Aa[:4, :4] = A[b]
        Aa[4:, :4] = np.outer(Bw, C[b, 0])
        Aa[4:, 4:] = Aw
        Ba = np.concatenate([Bu[b], np.zeros(8)])[:, None]
        Ca = np.concatenate([np.zeros(4), Cw])[None, :]
        x0 = np.concatenate([[u[0], u[0]], np.zeros(10)])
        _, y, _ = scipy.signal.lsim((Aa, Ba, Ca, [[0.0]]), U=u, T=t, X0=x0, interp=True)
        ref = np.sqrt(np.mean(np.asarray(y) ** 2))
        assert res.weighted_rms["acceleration"][b] == pytest.approx(ref, rel=1e-9)


def test_weighted_rms_leaves_the_other_results_unchanged() -> None:
    from app.engine.simulate import merge_results

    rng = np.random.default_rng(6)
    P = random_params(rng, 40)
    qp = QuarterCarParams.from_values(**{k[6:]: P[k] for k in sp.PARAMETERS[:5]})
    u = periodic_road(3, 20.0, 1e-3, 2.0, 200, (0.01, 3.0)) * iso8608_scale(256e-6, 0.1, 2.0)
    plain = simulate(qp, u, 1e-3, envelope=True)
    both = simulate(qp, u, 1e-3, envelope=True, weighted_rms=True)
    assert plain.weighted_rms is None and both.weighted_rms is not None
    for field in ("maximum", "minimum", "rms", "argmax_time", "argmin_time", "envelope_max"):
        for name in OUTPUTS:
            np.testing.assert_array_equal(getattr(plain, field)[name], getattr(both, field)[name])
    # chunked runs merge; thread count does not change the result
    parts = [
        simulate(qp[:17], u, 1e-3, weighted_rms=True),
        simulate(qp[17:], u, 1e-3, weighted_rms=True),
    ]
    merged = merge_results(parts)
    assert merged.weighted_rms is not None
    np.testing.assert_array_equal(
        merged.weighted_rms["acceleration"], both.weighted_rms["acceleration"]
    )
    one = simulate(qp, u, 1e-3, weighted_rms=True, threads=1)
    assert one.weighted_rms is not None
    np.testing.assert_array_equal(
        one.weighted_rms["acceleration"], both.weighted_rms["acceleration"]
    )
    # through the vehicle problem (the call the analysis uses)
    from app.engine.vehicle import Iso8608Road, QuarterCarProblem

    base = dict(PAPER)
    problem = QuarterCarProblem(base, Iso8608Road((0.01, 3.0), 200, 3, 2.0), 1e-3)
    r = problem.simulate({"model.m1": [300.0, 320.0]}, weighted_rms=True)
    assert r.weighted_rms is not None and r.weighted_rms["acceleration"].shape == (2,)
    assert problem.simulate({"model.m1": [300.0]}).weighted_rms is None


def test_light_damping_needs_more_points_as_documented() -> None:
    P = random_params(np.random.default_rng(12), 40)
    P["model.c1"] = np.full(40, 100.0)  # damping ratios ~0.01-0.03
    ref = dense_statistics(P, PAPER_ROAD, n=60_000)
    got = sp.spectral_statistics(P, PAPER_ROAD, ["acceleration", "tire_force"], ["rms"], points=8)
    for name in ("acceleration", "tire_force"):
        np.testing.assert_allclose(got[name]["rms"], ref[name]["rms"], rtol=1e-4)


@pytest.mark.parametrize("rows", [7, 300, 1300])
def test_statistics_of_a_row_do_not_depend_on_the_batch(rows: int) -> None:
    """Each row's statistics come from that row alone, bit for bit, whatever batch it is in: the
    chunking by :data:`app.engine.spectral._CHUNK_ROWS` relies on it, and so does any split of
    the spectral searches between parts (a search's batches then hold other rows)."""
    rng = np.random.default_rng(rows)
    p: dict[str, Any] = {
        "model.m1": rng.uniform(250.0, 350.0, rows),
        "model.m2": rng.uniform(25.0, 45.0, rows),
        "model.k1": rng.uniform(15e3, 30e3, rows),
        "model.c1": rng.uniform(1e3, 4e3, rows),
        "model.k2": rng.uniform(1.2e5, 2e5, rows),
        "model.g": np.full(rows, 9.81),
        "road.G0": rng.uniform(1e-4, 6e-4, rows),
        "road.n0": np.full(rows, 0.1),
        "road.w": rng.uniform(1.5, 2.5, rows),
        "road.velocity": rng.uniform(10.0, 30.0, rows),
    }
    road = sp.SpectralRoad((0.011, 2.83), 10.0)
    whole = sp.spectral_statistics(p, road)
    cut = rows // 3
    parts = [
        sp.spectral_statistics({k: v[sl] for k, v in p.items()}, road)
        for sl in (slice(0, cut), slice(cut, rows))
    ]
    single = sp.spectral_statistics({k: v[rows - 1 : rows] for k, v in p.items()}, road)
    for out, stats in whole.items():
        for stat, values in stats.items():
            joined = np.concatenate([parts[0][out][stat], parts[1][out][stat]])
            assert np.array_equal(joined.view(np.uint64), values.view(np.uint64)), (out, stat)
            assert single[out][stat].view(np.uint64)[0] == values.view(np.uint64)[-1]
