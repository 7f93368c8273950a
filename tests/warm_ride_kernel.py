"""The nonlinear ride kernel compiled into numba's cache, or loaded from it, once per checkout:
``python -m tests.warm_ride_kernel``.

Its compile takes some 110 s of one core. Every process that needs it first takes an exclusive
lock on a file beside the kernel's cache (:func:`lock_path`), calls it once on a tiny half car,
and lets go: a process that comes while another compiles waits and then loads what numba wrote
(about a second). ``.ci/run`` starts this module in the background before the lint stage, so
that the compile overlaps lint and the unit lane's first files instead of stalling a worker;
``tests/conftest.py``'s session fixture ``ride_kernel_compiled`` calls :func:`ride_kernel_ready`
for the tests that run the kernel.
"""

from __future__ import annotations

import fcntl
from pathlib import Path

__all__ = ["lock_path", "ride_kernel_ready"]


def lock_path() -> Path:
    """The lock file: in the ride package's ``__pycache__``, where numba caches the kernel."""
    import app.engine.ride

    folder = Path(app.engine.ride.__file__).parent / "__pycache__"
    folder.mkdir(exist_ok=True)
    return folder / "fuzzyride-ride-kernel.lock"


def ride_kernel_ready() -> None:
    """Compile or load the kernel in this process, under the lock (module docstring)."""
    import numpy as np

    from app.engine.nonlinear import Damper, Elements, Stop
    from app.engine.ride import half_car, simulate_ride_nonlinear
    from tests.test_ride_models import HALF

    model = half_car()
    values = {k: np.full(1, v) for k, v in HALF.items()}
    values["model.front.c1"] = np.zeros(1)
    values["model.rear.c1"] = np.zeros(1)
    elements = Elements(
        tire="unilateral",
        damper=Damper.bilinear(1000.0, 3000.0),
        bump_stop=Stop(np.array([0.03])),
        rebound_stop=Stop(np.array([0.02])),
    )
    with lock_path().open("w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            simulate_ride_nonlinear(
                model.build(values),
                {"front": elements, "rear": elements},
                model.output_names[:1],
                np.zeros((2, 3)),
                1e-3,
                road_index=np.array([[0, 1]]),
                threads=1,
            )
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


if __name__ == "__main__":
    ride_kernel_ready()
