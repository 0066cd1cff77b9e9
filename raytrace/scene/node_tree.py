"""The node hierarchy of a glTF scene that was read on its own, kept on the loaded scene
(``Scene.nodes``) so that a radiosity bake can be written back into it (:mod:`radiosity.gltf_nodes`).

The scene model itself is flat: every primitive of every mesh node becomes one object in world
space (:mod:`raytrace.scene.gltf`). A :class:`NodeTree` remembers which node each object came
from and each node's name, children, local transform (``matrix`` or ``translation``/``rotation``/
``scale``, exactly as the file wrote it), camera and ``extras``, with the world matrix the reader
computed, so that a baked object can be put back in its node's local frame.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

#: the keys of a glTF node that a bake keeps as they are (children and camera are renumbered)
KEPT = ("name", "matrix", "translation", "rotation", "scale", "extras")
IDENTITY = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]


@dataclass
class NodeTree:
    name: str = ""                                   # the glTF scene's name ("" when it has none)
    roots: list = field(default_factory=list)        # indices into ``nodes``
    nodes: list = field(default_factory=list)        # glTF node dicts: KEPT keys, "children", "camera"
    world: list = field(default_factory=list)        # (4, 4) float64 world matrix of each node, file units
    cameras: list = field(default_factory=list)      # the file's camera dicts, as written
    objects: dict = field(default_factory=dict)      # scene object name → index of the node it came from
    camera: int | None = None                        # index into ``cameras`` of the scene's chosen camera


def from_gltf(doc: dict, roots: list, worlds: dict, objects: dict, camera_node: int | None) -> NodeTree:
    """The tree of the nodes the reader visited (``worlds``: node index → world matrix), in the
    file's order (indices are the file's when the scene holds every node); ``objects``: object
    name → file node index; ``camera_node``: the file node holding the chosen camera, or None."""
    kept = sorted(worlds)
    new = {ni: k for k, ni in enumerate(kept)}
    cams = [copy.deepcopy(c) for c in doc.get("cameras", [])]
    nodes = []
    for ni in kept:
        src = doc["nodes"][ni]
        node = {k: copy.deepcopy(src[k]) for k in KEPT if k in src}
        if node.get("matrix") == IDENTITY:
            del node["matrix"]   # the default, which the glTF validator warns about when written
        children = [new[c] for c in src.get("children", []) if c in new]
        if children:
            node["children"] = children
        if "camera" in src:
            node["camera"] = src["camera"]
        nodes.append(node)
    scenes = doc.get("scenes", [])
    name = scenes[doc.get("scene", 0)].get("name", "") if scenes else ""
    return NodeTree(name=str(name), roots=[new[r] for r in roots if r in new], nodes=nodes,
                    world=[np.asarray(worlds[ni], np.float64) for ni in kept], cameras=cams,
                    objects={o: new[ni] for o, ni in objects.items()},
                    camera=None if camera_node is None else doc["nodes"][camera_node]["camera"])
