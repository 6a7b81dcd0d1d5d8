"""Issue 27 item 4: ``brdf plot`` sets its y-axis from the measured data, not the sharpest fit.

Before: paper_white_rgb.bsdf (f_r ~ 0.25 sr^-1) against lambert + GGX alpha = 0.0006
(peak ~1e5 sr^-1, closed form D(0) / 4 = 1 / (4 pi alpha^2)) ran the axis 10 .. 1e5,
so the measured curve was not drawn at all.  Now the axis spans the measured values and
the spike is clipped at its top, with a note in the legend and the title.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf.materials import Traits, load
from brdf.plots import in_plane, lobe_figure

ALPHA = 0.0006
THETA_I = np.radians([0.0, 30.0, 60.0])


class _Measured:
    """A measured-like grey material (not a model): f_r = 0.25 (1 + 0.2 cos theta_o) sr^-1."""

    traits = Traits(colour="grey", lobes=("diffuse",))

    def eval(self, wi, wo, wavelength=None, x=None, y=None):
        wo = np.asarray(wo, float)
        return 0.25 * (1.0 + 0.2 * wo[..., 2])


def _limits_and_text(data):
    fig = lobe_figure(data)
    cart = [ax for ax in fig.axes if ax.name != "polar"]
    texts = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    return [ax.get_ylim() for ax in cart], " ".join(texts), fig._suptitle.get_text()


def _check(data, measured_index=0):
    measured = data.values[measured_index]
    m_lo, m_hi = float(measured[measured > 0].min()), float(measured.max())
    spike = float(data.values[1].max())
    # The closed-form GGX peak (grey lambert 0.8/pi + D(0)/4 with F ~ 0.04) is far above.
    assert spike > 1e3
    limits, legend, title = _limits_and_text(data)
    for lo, hi in limits:
        assert lo <= m_lo and m_hi <= hi, (lo, hi, m_lo, m_hi)
        assert hi < spike
        assert hi <= 10 * 10 ** np.ceil(np.log10(m_hi))  # within a decade of the data
    assert "clipped at" in legend and f"{spike:.2g}" in legend
    assert "clipped above" in title


def test_axis_from_measured_like_material():
    fit = load(f"lambert:albedo=0.8+ggx:alpha={ALPHA}")
    data = in_plane([_Measured(), fit], THETA_I, names=["measured", "spike"])
    assert data.measured == [True, False]
    _check(data)


def test_no_measured_material_keeps_all_values_on_axis():
    data = in_plane(
        [load("lambert:albedo=0.8"), load(f"lambert:albedo=0.8+ggx:alpha={ALPHA}")],
        THETA_I,
        names=["a", "b"],
    )
    assert data.measured == [False, False]
    limits, legend, title = _limits_and_text(data)
    spike = float(data.values[1].max())
    assert all(hi >= spike for _, hi in limits)
    assert "clipped" not in legend and "clipped" not in title


@pytest.mark.parametrize("name", ["paper_white_rgb.bsdf", "satin_rosaline_rgb.bsdf"])
def test_shared_rgl_files_against_a_spike(shared_data, name):
    path = shared_data / "rgl" / name
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    data = in_plane(
        [load(str(path)), load(f"lambert:albedo=0.8+ggx:alpha={ALPHA}")],
        THETA_I,
        names=[name, "spike"],
    )
    assert data.measured == [True, False]
    _check(data)
