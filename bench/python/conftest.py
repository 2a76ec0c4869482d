"""pytest-benchmark suite of the uwml Python API. Off by default: `pytest tests` never
collects bench/, and this directory runs only when named (`make bench`, bench/run_all.py):

    .venv/bin/python -m pytest bench/python --benchmark-json=target/bench/pytest_benchmark.json
"""

import pytest

pytest.importorskip("pytest_benchmark", reason="pip install -r bench/requirements.txt")
