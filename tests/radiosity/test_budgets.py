"""A bake whose patches or sample points cannot fit is refused in one line, before any work."""
import time

import pytest

import radiosity
import raytrace


@pytest.mark.parametrize("kw, key", [({"max_patch_area": 1e-6}, "max_patch_area"),
                                     ({"samples": 1_000_000_000}, "samples")])
def test_oversized_bake_is_refused_before_any_work(kw, key):
    t = time.perf_counter()
    with pytest.raises(ValueError) as e:
        radiosity.solve(raytrace.scenes.path("cornell_box_classic"), **kw)
    assert str(e.value).startswith(key + ":") and "limit on this machine" in str(e.value)
    assert "\n" not in str(e.value)
    assert time.perf_counter() - t < 5.0   # refused from estimates, not after cutting 1.9 T patches
