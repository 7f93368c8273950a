"""app.engine.sobol against scipy.stats.qmc.Sobol: the same points, bit for bit."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.stats import qmc

from app.engine.sobol import scrambled_sobol


@pytest.mark.parametrize("d", [1, 2, 3, 4, 6, 9, 13, 40])
@pytest.mark.parametrize("seed", [0, 7, 123456789, 2**64 - 1])
@pytest.mark.parametrize("m", [0, 1, 2, 5, 11])
def test_same_bits_as_scipy(d: int, seed: int, m: int) -> None:
    ours = scrambled_sobol(d, seed, m)
    ref = qmc.Sobol(d, scramble=True, seed=seed).random_base2(m)
    assert ours.shape == ref.shape == (2**m, d)
    assert ours.dtype == np.float64
    assert np.array_equal(ours.view(np.uint64), ref.view(np.uint64))


@pytest.mark.parametrize("n", [2, 3, 10, 200])
def test_the_design_search_draws_scipys_first_n_points(n: int) -> None:
    """The ``sobol`` design method takes ``qmc.Sobol(...).random(n)``'s points from the
    power-of-2 run holding them."""
    import warnings

    from app.engine.design import DesignSettings, OuterSearch

    settings = DesignSettings(
        names=("a", "b"), lower=(0.0, 1.0), upper=(2.0, 5.0), designs=n, method="sobol", seed=42
    )
    search = OuterSearch(settings)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy: n not a power of 2
        u = qmc.Sobol(2, scramble=True, seed=42).random(n)
    ref = np.array([0.0, 1.0]) + u * np.array([2.0, 4.0])
    assert np.array_equal(search._sobol.view(np.uint64), ref.view(np.uint64))


def test_a_different_seed_gives_different_points() -> None:
    assert not np.array_equal(scrambled_sobol(3, 1, 4), scrambled_sobol(3, 2, 4))


def test_rejects_bad_sizes() -> None:
    for d, m in ((0, 3), (2, -1), (2, 31)):
        with pytest.raises(ValueError):
            scrambled_sobol(d, 0, m)


def test_does_not_import_scipy_stats() -> None:
    code = (
        "import sys; from app.engine.sobol import scrambled_sobol; scrambled_sobol(3, 5, 10); "
        "print('scipy.stats' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
