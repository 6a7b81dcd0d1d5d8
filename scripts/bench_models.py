#!/usr/bin/env python3
"""Model evaluation, ns per (direction, wavelength), beside Mitsuba 3 and numpy (one suite
measurement).

Thin wrapper over :mod:`brdf.bench.models` (the same as ``brdf bench --only models``)::

    python3 scripts/bench_models.py [--quick] [--json] [--out DIR]

Mitsuba's llvm variants need libLLVM >= 16; where it is missing the peer is reported
absent with what to install (``../shared/PEERS.md``).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from brdf.cli.bench import script_main  # noqa: E402

if __name__ == "__main__":
    sys.exit(script_main(only="models"))
