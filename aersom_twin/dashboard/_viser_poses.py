"""Pose updates of scene nodes for the 40 Hz scene stream, on viser 1.1.1 (pinned in pyproject.toml).

``handle.position = p`` in viser casts the value, compares it with ``np.allclose`` (about 15 us: a
third of the scene stream's CPU with 17 bodies at 40 Hz) and queues a ``SetPositionMessage``;
``set_pose`` does the same with plain floats: the handle's state and the queued messages are what the
public setters give (tests/test_dashboard.py compares them), including their skip of a vector within
``np.allclose``'s default tolerance of the current one. Any other handle (a test double, a future
viser without these internals) goes through the public setters.
"""

from __future__ import annotations

from viser import _messages
from viser._scene_handles import SceneNodeHandle

_RTOL, _ATOL = 1e-5, 1e-8  # np.allclose's defaults, as viser's setters use them


def _close(new: list[float], current) -> bool:
    """``np.allclose(new, current)`` for short float vectors (``current``: the handle's array)."""
    for a, b in zip(new, current.tolist()):
        if not abs(a - b) <= _ATOL + _RTOL * abs(b):  # also False for NaN, as allclose
            return False
    return True


def set_pose(handle, position: list[float], wxyz: list[float]) -> None:
    """``handle.position = position; handle.wxyz = wxyz`` (3 and 4 finite floats)."""
    impl = getattr(handle, "_impl", None)
    if not isinstance(handle, SceneNodeHandle) or impl is None or impl.removed or len(position) != 3 or len(wxyz) != 4:
        handle.position = position
        handle.wxyz = wxyz
        return
    queue = impl.api._queue_scene_message
    if not _close(position, impl.position):
        impl.position[:] = position
        queue(_messages.SetPositionMessage(impl.name, tuple(position)))
    if not _close(wxyz, impl.wxyz):
        impl.wxyz[:] = wxyz
        queue(_messages.SetOrientationMessage(impl.name, tuple(wxyz)))
