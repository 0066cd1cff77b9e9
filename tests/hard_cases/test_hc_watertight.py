"""Hard case 1, watertightness: rays from inside closed meshes aimed exactly at every vertex and
every edge midpoint must all hit (Woop et al.'s watertight test over padded BVH boxes).

A naive renderer loses some of these rays in two places: the BVH's float32 slab test culls the
box of the triangle the ray grazes at its edge, or a non-watertight triangle test (Möller–Trumbore)
lets a ray slip between the two triangles that share the edge. Embree (robust mode) is traced on
the same float32 rays and triangles and its misses are reported, not asserted.
"""
import tomllib

import numpy as np
import pytest
import trimesh

import raytrace
from raytrace.scene.model import shipped_scene
from conftest import mesh_scene
from hc_tools import trace_and_verify, unique_rows, vertex_and_edge_targets


def aim(scene, origin, targets, report, label):
    """Trace rays origin → every target; return (our misses, Embree misses, our result)."""
    o = np.broadcast_to(np.asarray(origin, float), targets.shape).copy()
    d = targets - o
    ours, agree, _ = trace_and_verify(scene, o, d)
    miss = int((ours["triangle"] < 0).sum())
    report(f"watertight {label:34s} {len(targets):6d} rays: our misses {miss}, Embree misses "
           f"{agree.rays - agree.hits_embree} ({agree.summary()})")
    return miss, agree.rays - agree.hits_embree, ours


def along_edges(vertices, faces, n=32):
    """n − 1 evenly spaced points inside every edge (besides the midpoint, which is one of them)."""
    tri = np.asarray(vertices, float)[faces]
    p = np.concatenate([tri[:, 0], tri[:, 1], tri[:, 2]])
    q = np.concatenate([tri[:, 1], tri[:, 2], tri[:, 0]])
    f = (np.arange(1, n) / n)[None, :, None]
    return unique_rows((p[:, None] * (1 - f) + q[:, None] * f).reshape(-1, 3))


def check_distances(ours, origin, targets):
    """Every hit lies at the aimed point (the meshes are convex seen from the origin)."""
    dist = np.linalg.norm(targets - origin, axis=1)
    np.testing.assert_allclose(ours["t"], dist, rtol=1e-5)


@pytest.mark.parametrize("subdivisions", [4, 5])
@pytest.mark.parametrize("origin", [(0.0, 0.0, 0.0), (0.1, -0.2, 0.3)], ids=["centre", "off_centre"])
def test_icosphere_vertices_and_edges(subdivisions, origin, report):
    ico = trimesh.creation.icosphere(subdivisions)
    scene = raytrace.load_scene(mesh_scene(ico.vertices, ico.faces))
    verts, mids = vertex_and_edge_targets(ico.vertices, ico.faces)
    for kind, targets in (("vertices", verts), ("edge midpoints", mids)):
        miss, _, ours = aim(scene, origin, targets, report, f"icosphere({subdivisions}) {kind} from {origin}")
        assert miss == 0
        if origin == (0.0, 0.0, 0.0):
            check_distances(ours, np.zeros(3), targets)


@pytest.mark.parametrize("origin", [(0.0, 0.0, 0.0), (0.1, -0.2, 0.3)], ids=["centre", "off_centre"])
def test_cube_vertices_and_edges(origin, report):
    box = trimesh.creation.box()
    scene = raytrace.load_scene(mesh_scene(box.vertices, box.faces))
    verts, mids = vertex_and_edge_targets(box.vertices, box.faces)
    along = along_edges(box.vertices, box.faces)
    for kind, targets in (("vertices", verts), ("edge midpoints", mids), ("points along edges", along)):
        miss, _, ours = aim(scene, origin, targets, report, f"cube {kind} from {origin}")
        assert miss == 0
        check_distances(ours, np.asarray(origin), targets)


def cornell():
    with open(shipped_scene("cornell_box_classic.toml"), "rb") as fh:
        return tomllib.load(fh)


@pytest.mark.parametrize("block", ["short_block", "tall_block"])
def test_cornell_block_from_inside(block, report):
    """The block's 5 faces, closed below by the floor it stands on (the full classic scene):
    from the block's interior centre, rays at every vertex and edge midpoint of its triangles."""
    data = cornell()
    scene = raytrace.load_scene(shipped_scene("cornell_box_classic.toml"))
    names = [o.name for o in scene.objects]
    obj = scene.objects[names.index(block)]
    centre = 0.5 * (obj.vertices.min(0) + obj.vertices.max(0))
    verts, mids = vertex_and_edge_targets(obj.vertices, obj.faces)
    along = along_edges(obj.vertices, obj.faces)
    for kind, targets in (("vertices", verts), ("edge midpoints", mids), ("points along edges", along)):
        miss, _, ours = aim(scene, centre, targets, report, f"cornell {block} {kind}")
        assert miss == 0
        # the first surface is the block itself (or, at its bottom rim, the floor under it)
        assert set(ours["object"].tolist()) <= {names.index(block), names.index("floor")}
        check_distances(ours, centre, targets)

    # the 5 faces alone: open at the bottom. A ray aimed exactly at the open rim (y = 0) passes
    # on either side of that boundary edge depending on float32 rounding, so those may miss;
    # every target on an edge shared by two faces must still be hit.
    alone = {"camera": data["camera"], "materials": data["materials"],
             "objects": [o for o in data["objects"] if o["name"] == block]}
    for kind, targets in (("vertices", verts), ("edge midpoints", mids), ("points along edges", along)):
        rim = np.abs(targets[:, 1]) < 1e-9
        miss, _, _ = aim(alone, centre, targets[~rim], report, f"{block} 5 faces, {kind} off the rim")
        assert miss == 0
        aim(alone, centre, targets[rim], report, f"{block} 5 faces, {kind} on the open rim")
