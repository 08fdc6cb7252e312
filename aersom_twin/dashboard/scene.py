"""3D scene sync: the robot drawn from the MuJoCo model, its poses streamed to every browser.

Meshes are sent once (geoms merged per body by ``sim.meshes.body_meshes``); afterwards only
poses change, all bodies of one frame inside ``server.atomic()`` so a browser never shows half
an update. A daemon thread streams at ``scene_rate_hz`` from the latest ``LiveSnapshot``; it
also draws the end-effector trail and the flight target. Replay uses the same body handles
(``show_poses``) with the live stream paused.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from typing import Any

import numpy as np

from aersom_twin.dashboard._viser_poses import set_pose
from aersom_twin.dashboard.runtime import BodyPose, LiveTwin
from aersom_twin.sim.meshes import body_meshes

log = logging.getLogger("aersom_twin.dashboard")


def _rgb_opacity(rgba) -> tuple[tuple[int, int, int], float | None]:
    r = np.clip(np.asarray(rgba, dtype=float), 0.0, 1.0)
    rgb = tuple(int(round(255 * c)) for c in r[:3])
    a = float(r[3]) if len(r) > 3 else 1.0
    return rgb, (a if a < 0.999 else None)


def _per_body_parts(meshes) -> dict[str, list[tuple[tuple, np.ndarray, np.ndarray]]]:
    """Merge a body's geoms by colour: {body: [(rgba, vertices (N, 3) f32, faces (M, 3) u32)]}.

    Accepts ``sim.meshes.body_meshes`` output ({body: [GeomMesh]}) or [(body, trimesh, rgba)]."""
    groups: dict[str, dict[tuple, list[tuple[np.ndarray, np.ndarray]]]] = {}
    items = meshes.items() if isinstance(meshes, dict) else ((b, [(m, c)]) for b, m, c in meshes)
    for body, geoms in items:
        by_color = groups.setdefault(body, {})
        for g in geoms:
            if isinstance(g, tuple) and len(g) == 3:
                V, F, rgba = np.asarray(g[0]), np.asarray(g[1]), g[2]
            elif isinstance(g, tuple):
                mesh, rgba = g
                V, F = np.asarray(mesh.vertices), np.asarray(mesh.faces)
            else:
                V, F, rgba = np.asarray(g.vertices_m), np.asarray(g.faces), g.rgba
            if float(np.asarray(rgba)[3]) <= 0.0 or len(F) == 0:
                continue
            by_color.setdefault(tuple(round(float(c), 3) for c in rgba), []).append((V, F))
    out: dict[str, list] = {}
    for body, by_color in groups.items():
        parts = []
        for rgba, pieces in by_color.items():
            offset, Vs, Fs = 0, [], []
            for V, F in pieces:
                Vs.append(V)
                Fs.append(F + offset)
                offset += len(V)
            parts.append((rgba, np.concatenate(Vs).astype(np.float32), np.concatenate(Fs).astype(np.uint32)))
        if parts:
            out[body] = parts
    return out


# A body's pose is sent again once it is this far from the pose last sent: 0.5 mm, and 0.5 mrad of
# rotation (a 1 m body's end moves 0.5 mm), under one pixel of the default view (~2.3 mm at 1280 px
# across 3 m). A hovering robot moves less than that in most 25 ms frames, and each pose property a
# client is sent costs the server ~40 us (viser's setter: cast, compare, message, buffer push).
POSE_TOLERANCE_M = 5e-4
POSE_TOLERANCE_QUAT = 2.5e-4  # quaternion components: |dq| ~ angle / 2


def _moved(p, q, sent) -> bool:
    """Whether ``p`` (3 floats, m) and ``q`` (wxyz) differ from ``sent`` = (p, q) by a tolerance."""
    if sent is None:
        return True
    sp, sq = sent
    if abs(p[0] - sp[0]) > POSE_TOLERANCE_M or abs(p[1] - sp[1]) > POSE_TOLERANCE_M \
            or abs(p[2] - sp[2]) > POSE_TOLERANCE_M:
        return True
    sign = 1.0 if q[0] * sq[0] + q[1] * sq[1] + q[2] * sq[2] + q[3] * sq[3] >= 0.0 else -1.0  # q and -q: one rotation
    return any(abs(sign * q[i] - sq[i]) > POSE_TOLERANCE_QUAT for i in range(4))


class SceneSync:
    """Robot bodies under ``/robot``; ``frames_sent`` counts streamed pose frames (for the
    30 Hz figure); ``paused`` stops the live stream (replay drives the bodies instead). A body is
    drawn within ``POSE_TOLERANCE_M`` / ``POSE_TOLERANCE_QUAT`` of its pose: smaller moves are not
    sent (``poses_sent`` / ``poses_skipped`` count them)."""

    def __init__(self, server: Any, live: LiveTwin, *, rate_hz: float = 30.0, trail_length: int = 200) -> None:
        self.server = server
        self.live = live
        self.rate_hz = rate_hz
        self.frames_sent = 0
        self.paused = False
        self._handles: dict[str, Any] = {}
        self._sent: dict[str, tuple[list[float], list[float]]] = {}  # body -> the pose its handle shows
        self.poses_sent = self.poses_skipped = 0
        self.parts: dict[str, list] = {}  # body -> [(rgba, V, F)] as drawn
        self._built_for: Any = None
        self._trail: deque[np.ndarray] = deque(maxlen=trail_length)
        self._trail_handle: Any = None
        self.show_trail = True
        self._target_handle: Any = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    # ---- meshes -----------------------------------------------------------------------------
    def build(self, twin: Any) -> None:
        """(Re)send the meshes of ``twin``'s bodies. Called again when the twin is replaced."""
        self._built_for = twin  # also on failure: retry only for the next twin, not every frame
        meshes = twin.body_meshes() if hasattr(twin, "body_meshes") else None
        if meshes is None:
            meshes = body_meshes(twin)
        self.build_from(meshes)

    def build_from(self, meshes) -> None:
        """Replace the drawn bodies by ``meshes`` ({body: [GeomMesh | (V, F, rgba)]})."""
        with self._lock:
            for h in self._handles.values():
                h.remove()
            self._handles.clear()
            self._sent.clear()
            self.parts = _per_body_parts(meshes)
            for body, parts in self.parts.items():
                node = self.server.scene.add_frame(f"/robot/{body}", show_axes=False)
                self._handles[body] = node
                # one mesh per colour inside the body: few nodes, and only the body node moves
                for k, (rgba, V, F) in enumerate(parts):
                    rgb, opacity = _rgb_opacity(rgba)
                    self.server.scene.add_mesh_simple(
                        f"/robot/{body}/m{k}", vertices=V, faces=F, color=rgb, opacity=opacity, flat_shading=False
                    )
            self._trail.clear()

    @property
    def body_names(self) -> list[str]:
        return list(self._handles)

    # ---- streaming --------------------------------------------------------------------------
    def start(self) -> None:
        self._thread = threading.Thread(target=self._loop, name="aersom-twin-scene", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def _loop(self) -> None:
        period = 1.0 / self.rate_hz
        next_t = time.perf_counter()
        last_t_s = None
        n = 0
        while not self._stop.is_set():
            next_t += period
            try:
                if not self.paused and self.live.twin is not self._built_for:
                    self.build(self.live.twin)
                snap = self.live.snapshot
                if not self.paused and snap.t_s != last_t_s:
                    last_t_s = snap.t_s
                    n += 1
                    self.show_poses(snap.poses, trail_point=snap.state.p_IE, draw_trail=(n % 6 == 0))
                    self._show_reference(snap.reference_p_IB)
            except Exception:  # drawing must never stop; log and keep streaming
                log.exception("scene sync failed")
            delay = next_t - time.perf_counter()
            if delay > 0:
                self._stop.wait(delay)
            else:
                next_t = time.perf_counter()

    def show_poses(self, poses: list[BodyPose], *, trail_point: np.ndarray | None = None,
                   draw_trail: bool = False) -> None:
        """Move every body to ``poses`` [(body, p_I (3,), quat_wxyz (4,))], in one atomic frame."""
        with self._lock, self.server.atomic():
            for body, p, q in poses:
                h = self._handles.get(body)
                if h is None:
                    continue
                pl, ql = np.asarray(p, dtype=float).tolist(), np.asarray(q, dtype=float).tolist()
                if not _moved(pl, ql, self._sent.get(body)):
                    self.poses_skipped += 1
                    continue
                set_pose(h, pl, ql)
                self._sent[body] = (pl, ql)
                self.poses_sent += 1
            if trail_point is not None:
                self._trail.append(np.asarray(trail_point, dtype=np.float32))
                if draw_trail and self.show_trail and len(self._trail) > 2:
                    pts = np.asarray(self._trail, dtype=np.float32)
                    seg = np.stack([pts[:-1], pts[1:]], axis=1)
                    if self._trail_handle is None:
                        self._trail_handle = self.server.scene.add_line_segments(
                            "/trail", points=seg, colors=(250, 120, 20), thickness=2.0, thickness_units="screen"
                        )
                    else:
                        self._trail_handle.points = seg
        self.frames_sent += 1

    def _show_reference(self, p: np.ndarray | None) -> None:
        """The flight reference the controller tracks now (the mission's or the gizmo's); hidden
        while there is none (a stand-mounted twin has no flight controller)."""
        h = self._target_handle
        if p is None:
            if h is not None and h.visible:
                h.visible = False
            return
        if h is None:
            h = self._target_handle = self.server.scene.add_icosphere(
                "/targets/reference", radius=0.025, color=(255, 170, 0), opacity=0.8, cast_shadow=False)
        elif not h.visible:
            h.visible = True
        h.position = tuple(float(x) for x in p)

    def set_trail_visible(self, visible: bool) -> None:
        self.show_trail = visible
        if self._trail_handle is not None:
            self._trail_handle.visible = visible

    def clear_trail(self) -> None:
        with self._lock:  # the stream thread turns the trail into an array under this lock
            self._trail.clear()
