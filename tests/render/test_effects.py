"""The effect planner: exactly the effects each scene needs, zero rays of every kind that is off,
and the same image as with every effect forced on where the extra effects contribute nothing."""
import numpy as np
import pytest

import raytrace
from raytrace import SceneError
from raytrace.tools.effect_scenes import FAMILY
from raytrace.render.effects import KERNEL_EFFECTS, plan

SIZE = dict(width=40, height=30, spp=1)
ALL_ON = {k: True for k in KERNEL_EFFECTS if k not in ("supersampling", "baked")}
RAY_OF = {"shadows": "shadow", "reflection": "reflection", "refraction": "refraction"}


@pytest.mark.parametrize("name", list(FAMILY))
def test_planned_effects_are_exactly_the_expected_ones(name):
    scene, expected = FAMILY[name]
    p = plan(raytrace.load_scene(scene), spp=1, max_depth=5)
    on = {k for k, v in p.decisions.items() if v.on}
    assert on == expected, {k: v.reason for k, v in p.decisions.items()}


@pytest.mark.parametrize("name", list(FAMILY))
def test_off_effects_cast_no_rays_and_forcing_them_on_changes_nothing(name):
    scene, expected = FAMILY[name]
    planned = raytrace.render(scene, **SIZE)
    for effect, kind in RAY_OF.items():
        if effect not in expected:
            assert planned.stats["rays"][kind] == 0, (effect, planned.stats["rays"])
        else:
            assert planned.stats["rays"][kind] > 0
    forced = raytrace.render(scene, effects=ALL_ON, **SIZE)
    # tolerance: none; the planned kernel runs the same arithmetic on every path that contributes
    np.testing.assert_array_equal(planned.image, forced.image)
    if "shadows" not in expected:
        assert forced.stats["rays"]["shadow"] > 0  # forcing on really traced them


def test_forcing_off_a_needed_effect_warns_and_removes_it():
    scene, _ = FAMILY["shadowing_pair"]
    res = raytrace.render(scene, effects={"shadows": False}, **SIZE)
    assert res.stats["rays"]["shadow"] == 0
    assert any("shadows forced off" in w for w in res.stats["warnings"])
    lit = raytrace.render(scene, **SIZE)
    assert res.image.sum() > lit.image.sum()  # the shadow is gone


def test_scene_file_effects_table_and_errors():
    scene, _ = FAMILY["shadowing_pair"]
    d = dict(scene, effects={"shadows": False})
    p = plan(raytrace.load_scene(d), 1, 5)
    assert not p.decisions["shadows"].on and p.decisions["shadows"].forced
    with pytest.raises(SceneError, match="effects.shadowz"):
        raytrace.load_scene(dict(scene, effects={"shadowz": False}))
    with pytest.raises(ValueError, match="unknown effect 'sparkle'"):
        plan(raytrace.load_scene(scene), 1, 5, force={"sparkle": True})


def test_bounce_depth_stops_where_contributions_fall_below_the_cutoff():
    scene, _ = FAMILY["one_mirror"]
    sc = raytrace.load_scene(scene)
    # kr = 0.8: 0.8^30 = 1.2e-3 > 1e-3 > 0.8^31
    assert plan(sc, 1, 100, cutoff=1e-3).depth == 30
    assert plan(sc, 1, 4, cutoff=1e-3).depth == 4
    a = raytrace.render(sc, max_depth=100, **SIZE)
    b = raytrace.render(sc, max_depth=30, **SIZE)
    np.testing.assert_array_equal(a.image, b.image)


def test_per_light_shadow_rays():
    scene, _ = FAMILY["unblockable_light"]   # the ball stands beside the floor
    d = dict(scene, lights=scene["lights"] + [{"type": "point", "position": [8, 1.5, 0], "intensity": 5}])
    p = plan(raytrace.load_scene(d), 1, 5)
    assert p.occludable == [False, True]  # the second light is low beyond the ball: it shadows the floor
    res = raytrace.render(d, **SIZE)
    assert 0 < res.stats["rays"]["shadow"] < res.stats["rays"]["primary"]


def test_radiosity_pass_only_when_asked():
    scene, _ = FAMILY["diffuse_only"]
    assert not plan(raytrace.load_scene(scene), 1, 5).decisions["radiosity"].on
    assert "radiosity" not in raytrace.render(scene, **SIZE).stats
