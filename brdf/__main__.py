"""``python -m brdf``: the ``brdf`` command (see :mod:`brdf.cli`)."""

import sys

from .cli import main

sys.exit(main())
