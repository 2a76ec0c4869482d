"""Files shipped with the package, found from any working directory.

``demo.toml`` is a byte-identical copy of the repository's ``configs/demo.toml`` (the
canonical one; ``tests/test_package.py`` fails when they differ). The ``paper-experiment``
bench file is compiled into the extension instead (:func:`uwml.paper_experiment_bench_toml`).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def demo_config_text() -> str:
    """The text of the shipped demo configuration (the runtime's ``--config`` for ``uwml demo``)."""
    return (resources.files(__name__) / "demo.toml").read_text(encoding="utf-8")


def demo_config_path() -> Path:
    """A filesystem path of the shipped demo configuration.

    Installed from a wheel or in development mode the package lives in a directory, so the file
    is the package's own; a zip import would need a temporary copy, which this package does not
    support (its extension module cannot be imported from a zip either).
    """
    p = resources.files(__name__) / "demo.toml"
    path = Path(str(p))
    if not path.is_file():
        raise FileNotFoundError(f"the shipped demo configuration is missing: {path}")
    return path
