"""What every ``brdf`` command's ``--help`` ends with: its exit statuses and one example.

One table, read three ways: :func:`epilog` gives each sub-parser its epilog
(:func:`brdf.cli.build_parser`), :func:`exit_status_markdown` is the table of
docs/cli.md, and tests/unit/test_cli_help.py checks both against the codes the
commands' ``run`` functions can return (read from their source), so a new exit
code cannot go undocumented.  Pure data: importing it costs nothing at start-up.
"""

from __future__ import annotations

import textwrap

__all__ = ["OK", "USER_ERROR", "NOT_CONVERGED", "INTERRUPTED", "COMMON_EXITS", "EXITS",
           "EXAMPLES", "exit_statuses", "epilog", "exit_status_markdown"]

#: the command did what it was asked
OK = 0
#: a user error or a usage error (one line ``brdf CMD: error: ...``); also a bug's traceback
USER_ERROR = 1
#: the command finished and wrote its output, but the result is not trustworthy as it is
NOT_CONVERGED = 3
#: Ctrl-C (128 + SIGINT)
INTERRUPTED = 130

#: the statuses :func:`brdf.cli.main` gives every command
COMMON_EXITS = {
    OK: "success (also after --help)",
    USER_ERROR: "an error: bad input, a usage error, a path that cannot be read or written "
                "(one line 'brdf CMD: error: ...'); also a bug (its traceback prints)",
    INTERRUPTED: "interrupted (Ctrl-C)",
}

#: the statuses a command adds to :data:`COMMON_EXITS` (code -> meaning)
EXITS: dict[str, dict[int, str]] = {
    "bench": {NOT_CONVERGED: "a measurement failed (its record in bench.json says why); "
                             "the report is still written"},
    "convert": {},
    "demo": {},
    "fit": {NOT_CONVERGED: "a result is printed (and stored with -o) but a fit did not "
                           "converge, or a model of --all/several --model failed; "
                           "--per-texel: a texel failed or did not converge, or the maps are "
                           "incomplete"},
    "generate": {},
    "info": {},
    "plot": {},
    "reduce": {},
    "render": {},
    "sample": {},
}

#: one example a command's --help shows, runnable as written from the project root (the
#: shared data beside it as ../shared) in the order given
EXAMPLES: dict[str, str] = {
    "bench": "brdf bench --quick --only store --out bench-results",
    "convert": 'brdf convert "lambert:albedo=0.5+ggx:alpha=0.1,fresnel=conductor,eta=1.5,k=2,'
               'shadowing=separable" scene.xml && mitsuba -m scalar_rgb scene.xml',
    "demo": "brdf demo --out out/demo",
    "fit": 'brdf generate --model "ggx:alpha=0.2" -o campaign.h5 && '
           "brdf fit campaign.h5 --model ggx -o fit.h5",
    "generate": 'brdf generate --model "lambert:albedo=0.3+ggx:alpha=0.1" --plan fibonacci '
                "--seed 1 -o campaign.h5",
    "info": 'brdf generate --model "ggx:alpha=0.2" -o campaign.h5 && brdf info campaign.h5',
    "plot": 'brdf plot "ggx:alpha=0.2" "ggx:alpha=0.25" -o lobes.png --no-spheres',
    "reduce": "brdf convert ../shared/data/rgl/paper_white_rgb.bsdf paper.h5 && "
              "brdf reduce paper.h5 --tol 0.01 -o paper_reduced.h5",
    "render": 'brdf render --material "lambert:albedo=0.5+ggx:alpha=0.1" --light D65 '
              "-o sphere.exr --png sphere.png",
    "sample": 'brdf generate --model "ggx:alpha=0.2" -o campaign.h5 && '
              "brdf sample campaign.h5 --model ggx --max-steps 400 -o chains.h5",
}

_NOTES = {"sample": "the verdict (converged or NOT CONVERGED) is in the summary line; "
                    "the status is 0 either way"}


def exit_statuses(command: str) -> dict[int, str]:
    """Every exit status of ``brdf COMMAND``, code -> meaning, sorted by code."""
    return dict(sorted({**COMMON_EXITS, **EXITS.get(command, {})}.items()))


def epilog(command: str) -> str:
    """The end of ``brdf COMMAND --help``: exit statuses and an example (pre-formatted)."""
    lines = ["exit status:"]
    for code, what in exit_statuses(command).items():
        lines.append(textwrap.fill(what, 79, initial_indent=f"  {code:<4} ",
                                   subsequent_indent=" " * 7))
    if command in _NOTES:
        lines.append(textwrap.fill(_NOTES[command], 79, initial_indent=" " * 7,
                                   subsequent_indent=" " * 7))
    lines += ["", "example:", f"  {EXAMPLES[command]}"] if command in EXAMPLES else []
    return "\n".join(lines)


def exit_status_markdown() -> str:
    """The exit-status table of docs/cli.md (one row per command and code)."""
    rows = ["| command | status | meaning |", "|---|---|---|"]
    rows += [f"| every command | {c} | {w} |" for c, w in COMMON_EXITS.items()]
    for command in sorted(EXITS):
        for code, what in EXITS[command].items():
            rows.append(f"| `brdf {command}` | {code} | {what} |")
        if command in _NOTES:
            rows.append(f"| `brdf {command}` | | {_NOTES[command]} |")
    return "\n".join(rows)
