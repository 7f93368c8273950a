"""The same spec gives the same result in any process, whatever its BLAS thread count."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from tests.factories import quick_spec, write_spec


def test_result_is_identical_across_blas_thread_counts(tmp_path: Path) -> None:
    data = quick_spec(duration=1.0, points=4, max_iterations=4, envelope_pool=8, samples=8)
    spec = write_spec(tmp_path, data)
    docs = []
    for threads in ("1", "2"):
        env = {**os.environ, "OPENBLAS_NUM_THREADS": threads, "OMP_NUM_THREADS": threads}
        out = tmp_path / f"t{threads}"
        subprocess.run(
            [
                sys.executable,
                "-m",
                "app.cli",
                "run",
                str(spec),
                "--out",
                str(out),
                "--quiet",
                "--workers",
                "1",
            ],
            check=True,
            env=env,
            capture_output=True,
            timeout=300,
        )
        doc = json.loads((out / "result.json").read_text())
        doc.pop("elapsed_s")
        docs.append(doc)
    assert docs[0] == docs[1]
