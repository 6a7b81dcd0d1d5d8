"""How a fit looks against the material it was fitted to, and the model ladder.

A layer above :mod:`brdf.render` (it renders fits and measured files) and below the
command line: :mod:`brdf.verdict.colour` gives each fit its verdict in colour (CIEDE2000
between renders of the fit and of the measured material, under D65 and a second light);
:mod:`brdf.verdict.ladder` fits a ladder of models and ranks them by that verdict
(``brdf fit DATA --model auto``).
"""

from __future__ import annotations

from .colour import DEFAULT_LIGHT, THRESHOLD, Reference, reference_of, verdict
from .ladder import LADDER, Ladder, run_ladder, save_ladder

__all__ = ["DEFAULT_LIGHT", "THRESHOLD", "Reference", "reference_of", "verdict", "LADDER",
           "Ladder", "run_ladder", "save_ladder"]
