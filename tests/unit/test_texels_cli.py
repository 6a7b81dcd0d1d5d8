"""The per-texel options of ``brdf fit`` (brdf.cli._texels): one summary line, --json,
resume, clear errors."""

from __future__ import annotations

import argparse
import json
import re

import numpy as np
import pytest

from brdf.cli import _texels
from brdf.cli import fit as fit_cli
from brdf.errors import BRDFValueError
from brdf.fit.texels.maps import load_maps

from .test_texels_helpers import NX, NY, sv_file, truth_maps


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return sv_file(tmp_path_factory.mktemp("cli") / "sv.h5")


def _parse(argv):
    p = argparse.ArgumentParser()
    fit_cli.add_arguments(p)
    _texels.add_arguments(p)
    return p.parse_args(argv)


def test_json_and_maps(data, tmp_path, capsys):
    out = tmp_path / "maps.h5"
    args = _parse([str(data), "--model", "blinn_phong", "--per-texel", "--scheduler",
                   "synchronous", "--block", "4", "-o", str(out), "--json"])
    assert _texels.run(args) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["texels_fitted"] == NX * NY and payload["maps"]["complete"] is True
    assert payload["scheduler"] == "synchronous" and payload["n_blocks"] == 2
    m = load_maps(out)
    kd = truth_maps()["kd"].T
    assert np.max(np.abs(m.param("kd") - kd) / kd) < 1e-6


def test_summary_line_and_resume(data, tmp_path, capsys):
    out = tmp_path / "maps.h5"
    argv = [str(data), "--model", "blinn_phong", "--per-texel", "--scheduler", "synchronous",
            "-o", str(out), "-q"]
    assert _texels.run(_parse(argv)) == 0
    line = capsys.readouterr().out.strip().splitlines()
    assert len(line) == 1 and f"{NX * NY}/{NX * NY} texels fitted" in line[0]
    assert _texels.run(_parse(argv)) == 0
    done = re.search(r"(\d+) of (\d+) blocks already done", capsys.readouterr().out)
    assert done and done.group(1) == done.group(2)


def test_fixed_parameter_and_mcmc_arg(data, tmp_path, capsys):
    out = tmp_path / "maps.h5"
    args = _parse([str(data), "--model", "blinn_phong", "--per-texel", "--scheduler",
                   "synchronous", "--fix", "exponent=20", "-o", str(out), "-q"])
    _texels.run(args)
    m = load_maps(out)
    assert m.labels == ["kd", "ks"]
    assert _texels._mcmc_arg("3") == 3 and _texels._mcmc_arg("0,1;2,0") == [(0, 1), (2, 0)]
    with pytest.raises(BRDFValueError, match="--mcmc expects"):
        _texels._mcmc_arg("a,b")


def test_errors(data, tmp_path):
    with pytest.raises(BRDFValueError, match="exactly one --model"):
        _texels.run(_parse([str(data), "--all", "--per-texel", "-o", str(tmp_path / "m.h5")]))
    with pytest.raises(BRDFValueError, match="needs -o MAPS"):
        _texels.run(_parse([str(data), "--model", "lambert", "--per-texel"]))
    with pytest.raises(BRDFValueError, match="block must be a positive"):
        _texels.run(_parse([str(data), "--model", "lambert", "--per-texel", "--block", "0",
                            "-o", str(tmp_path / "m.h5")]))


def test_options_the_host_has_are_not_added_twice():
    p = argparse.ArgumentParser()
    p.add_argument("--workers", type=str, default="host")
    _texels.add_arguments(p)  # no argparse conflict
    args = p.parse_args(["--per-texel", "--block", "3"])
    assert args.workers == "host" and args.block == 3 and args.per_texel


def test_brdf_fit_per_texel_dispatches(data, tmp_path, capsys):
    from brdf.cli import main

    out = tmp_path / "maps.h5"
    rc = main(["fit", str(data), "--model", "blinn_phong", "--per-texel", "--scheduler",
               "synchronous", "--block", "2", "-o", str(out), "--json"])
    payload = json.loads(capsys.readouterr().out)
    assert rc == 0 and payload["n_blocks"] == 3 and payload["maps"]["fitted"] == NX * NY
    assert main(["fit", str(data), "--model", "lambert", "--per-texel", "--block", "0",
                 "-o", str(tmp_path / "x.h5")]) == 1
    assert "block must be a positive" in capsys.readouterr().err
