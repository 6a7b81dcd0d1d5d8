"""A point light inside a sphere seen from outside is refused in one line (issue 26).

Such a light lights none of the sphere's outer surface: for a surface point p with
outward normal n = (p - c) / r and a light at L with |L - c| < r, (L - p) . n =
(L - c) . n - r < 0, so the image is black.  The library used to render it so.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf import models
from brdf.errors import BRDFValueError
from brdf.render import DirectionalLight, PointLight, Scene, Sphere, render
from brdf.render.pipeline import default_scene


def _lambert():
    return models.create("lambert", albedo=0.5)


@pytest.mark.parametrize("position", [(0.0, 0.0, 0.0), (0.3, -0.2, 0.5), (0.0, 0.0, 0.999)])
def test_point_light_inside_the_sphere_is_refused(position):
    with pytest.raises(BRDFValueError) as err:
        default_scene(_lambert(), [PointLight("D65", 2.0, position)], width=4, height=4)
    msg = str(err.value)
    assert "\n" not in msg
    assert "scene.lights[0].position" in msg and "inside scene.objects[0]" in msg
    assert "radius 1" in msg


def test_the_check_uses_the_sphere_centre_and_radius_and_every_light():
    mat = _lambert()
    off = Sphere(mat, center=(5.0, 0.0, 0.0), radius=2.0)
    lights = [DirectionalLight("D65"), PointLight("D65", 1.0, (6.5, 0.0, 0.0))]
    with pytest.raises(BRDFValueError, match=r"scene.lights\[1\].*inside scene.objects\[1\]"):
        Scene([Sphere(mat), off], lights, width=4, height=4)
    # the same light outside that sphere, or inside a sphere seen from inside: allowed
    Scene([Sphere(mat), Sphere(mat, center=(5.0, 0.0, 0.0), radius=1.0)], lights)
    Scene([Sphere(mat, radius=3.0, flip_normals=True)], [PointLight("D65", 1.0, (0, 0, 1))])


def test_a_light_moved_inside_after_the_scene_was_made_is_refused_by_render():
    scene = default_scene(_lambert(), [PointLight("D65", 1.0, (0.0, 0.0, 3.0))], width=4,
                          height=4)
    scene.lights[0].position = np.array([0.0, 0.0, 0.2])
    with pytest.raises(BRDFValueError, match=r"scene.lights\[0\].*inside scene.objects\[0\]"):
        render(scene)


def test_a_point_light_just_outside_still_lights_the_sphere():
    # |p| = 1.5 on +z: the cap facing it is lit (the refusal is not over-eager)
    img, _ = render(default_scene(_lambert(), [PointLight("D65", 1.0, (0.0, 0.0, 1.5))],
                                  width=9, height=9), space="XYZ")
    assert np.all(np.isfinite(img))
    # centre pixel: Y = albedo / pi * E * pi (the docstring's unit: white diffuser shows Y = E)
    # with E = I / d^2 = 1 / 0.5^2 at normal incidence: Y = 0.5 * 4 = 2 (10 nm bands: 1 %)
    assert img[4, 4, 1] == pytest.approx(2.0, rel=0.01)
