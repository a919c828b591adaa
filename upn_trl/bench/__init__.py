"""The performance harness: ``python -m upn_trl.bench.run`` (training and planning speed, side by
side), ``.render`` (renderer frames/s), ``.dataset`` (bytes per demo, collection and sampler
speed), and :mod:`.naive_upn`, the naive transcription of the paper's pseudo-code the planners are
measured against. Results go to ``outputs/bench/`` under the working directory.

Nothing else in ``upn_trl`` imports this package (``tests/test_benchmark_planners.py`` checks it).
"""

from pathlib import Path

RESULTS_DIR = Path("outputs") / "bench"
"""Where the harness writes its JSON and plots by default (relative to the working directory)."""
