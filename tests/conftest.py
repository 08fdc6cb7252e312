"""What several test files share: the repository root, a polling helper, an in-process dashboard on
temporary folders and the protobuf check of a recorded message.

Test modules import them by name (``from conftest import ROOT, wait_until``): pytest puts this
directory on ``sys.path`` for the rootless test files.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

ROOT = Path(__file__).resolve().parents[1]

T = TypeVar("T")


def wait_until(predicate: Callable[[], T], timeout_s: float, what: str, *, interval_s: float = 0.05) -> T:
    """Poll ``predicate`` until it returns something truthy and return that; an AssertionError
    naming ``what`` once ``timeout_s`` of wall time has passed without."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() >= deadline:
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(interval_s)


@contextlib.contextmanager
def serve_dashboard(root: Path, **config: Any) -> Iterator[Any]:
    """A ``Dashboard`` on a free port, its missions and recordings in ``root/missions`` and
    ``root/recordings`` (made here when missing), without the default scene; stopped on exit.
    ``config``: further ``ServeConfig`` fields."""
    from aersom_twin.dashboard.app import Dashboard
    from aersom_twin.dashboard.browser import free_port
    from aersom_twin.dashboard.config import ServeConfig

    for sub in ("missions", "recordings"):
        (root / sub).mkdir(parents=True, exist_ok=True)
    cfg = ServeConfig(port=free_port(), missions_dir=root / "missions", recordings_dir=root / "recordings",
                      default_scene=False, **config)
    d = Dashboard(cfg)
    try:
        yield d
    finally:
        d.stop()


def parse_with_file_schema(m: Any) -> Any:
    """The protobuf message ``m.raw`` parsed with the FileDescriptorSet stored in the file (not this
    package's classes); fails on bytes the schema does not describe (unknown fields)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    from google.protobuf.unknown_fields import UnknownFieldSet

    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(m.schema_data).file:
        pool.Add(fd)
    msg = message_factory.GetMessageClass(pool.FindMessageTypeByName(m.schema_name)).FromString(m.raw)

    def no_unknown(x):
        assert len(UnknownFieldSet(x)) == 0, x
        for f, v in x.ListFields():
            if f.message_type is not None:
                for sub in (v if f.is_repeated else [v]):
                    no_unknown(sub)

    no_unknown(msg)
    assert msg.SerializeToString() == m.raw
    return msg
