"""``shipped_scene`` finds the scenes of the checkout it runs from (not another installed copy's)."""
import pathlib

from raytrace.scene.model import shipped_scene

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_shipped_scene_is_the_checkouts_own():
    assert pathlib.Path(shipped_scene("cornell_box.toml")) == ROOT / "scenes" / "cornell_box.toml"
