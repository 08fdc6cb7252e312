"""The scene stream's pose setter (dashboard/_viser_poses.py) against viser's public setters: the same
handle state and the same queued messages, including viser's skip of an unchanged vector."""

from __future__ import annotations

import math

import numpy as np
import pytest
import viser

from aersom_twin.dashboard._viser_poses import set_pose
from aersom_twin.dashboard.browser import free_port


@pytest.fixture
def server():
    s = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    yield s
    s.stop()


def _captured(handle, apply):
    """(messages queued by ``apply(handle)``, the handle's position and wxyz after it)."""
    api = handle._impl.api
    sent = []
    original = api._queue_scene_message
    api._queue_scene_message = lambda m: (sent.append((type(m).__name__, m.name, tuple(getattr(
        m, "position", ())) or tuple(getattr(m, "wxyz", ())))), original(m))
    try:
        apply(handle)
    finally:
        del api._queue_scene_message
    return sent, handle.position.tolist(), handle.wxyz.tolist()


def _public(p, q):
    def apply(h):
        h.position = p
        h.wxyz = q
    return apply


def test_the_fast_setter_queues_what_the_public_setters_queue(server):
    a = server.scene.add_icosphere("/a", radius=0.1)
    b = server.scene.add_icosphere("/b", radius=0.1)
    rng = np.random.default_rng(0)
    half = math.sqrt(0.5)
    poses = [([0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]),  # as created: nothing sent
             ([0.1, -0.2, 1.5], [half, half, 0.0, 0.0]),
             ([0.1, -0.2, 1.5 + 1e-7], [half, 0.0, half, 0.0]),  # the position within allclose: only wxyz
             ([0.3, -0.2, 1.5], [half, 0.0, half, 0.0])]  # only the position
    poses += [(rng.normal(size=3).tolist(), (lambda v: (v / np.linalg.norm(v)).tolist())(rng.normal(size=4)))
              for _ in range(20)]
    from viser._scene_handles import SceneNodeHandle

    def refuse(self, value):
        raise AssertionError("set_pose went through the public setter")

    kinds = []
    for p, q in poses:
        want = _captured(a, _public(p, q))
        with pytest.MonkeyPatch.context() as mp:  # the fast path itself, not its fallback
            mp.setattr(SceneNodeHandle, "position", property(SceneNodeHandle.position.fget, refuse))
            mp.setattr(SceneNodeHandle, "wxyz", property(SceneNodeHandle.wxyz.fget, refuse))
            got = _captured(b, lambda h, p=p, q=q: set_pose(h, p, q))
        assert [m[0] for m in got[0]] == [m[0] for m in want[0]]
        assert [m[2] for m in got[0]] == [m[2] for m in want[0]]
        assert got[1:] == want[1:]
        kinds.append(len(got[0]))
    assert kinds[:4] == [0, 2, 1, 1]


def test_a_removed_node_is_refused_as_viser_refuses_it(server):
    h = server.scene.add_icosphere("/gone", radius=0.1)
    h.remove()
    with pytest.raises(RuntimeError, match="removed"):
        set_pose(h, [0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 0.0])
