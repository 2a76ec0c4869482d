"""Subcommands of ``uwml``; each module registers itself with :func:`uwml.cli.command`."""
from . import info  # noqa: F401
from . import compare, reproduce  # noqa: F401
from . import demo  # noqa: F401
from . import calibrate  # noqa: F401
from . import twin_compare  # noqa: F401
