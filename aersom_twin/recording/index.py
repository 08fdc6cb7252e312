"""The recordings index: one entry per MCAP file of a folder (mission, date, status, duration,
seed, finished), kept in ``index.json`` beside them and rebuilt from the files on demand.

Imports recording.reader and the standard library only.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

INDEX_NAME = "index.json"


def _fast_entry(path: Path) -> dict | None:
    """From the metadata of a finished file (no message is decoded)."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f)
        if reader.get_summary() is None:
            return None
        md = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    run, res = md.get("aersom.run"), md.get("aersom.result")
    if run is None or res is None:
        return None
    return {"mission": run.get("mission", path.stem), "date_utc": run.get("start_utc", ""), "status": res["status"],
            "reason": res["reason"], "duration_s": float(res["sim_time_s"]), "seed": int(run.get("seed", 0)),
            "finished": True}


def entry_for(path: str | Path) -> dict:
    """Index entry of one recording; unfinished files are read through the streaming fallback."""
    path = Path(path)
    try:
        e = _fast_entry(path)
    except Exception:  # noqa: BLE001 - unfinished: no footer/summary
        e = None
    if e is None:
        from aersom_twin.recording.reader import Recording

        rec = Recording.open(path)
        res = rec.result
        e = {"mission": rec.mission_name, "date_utc": rec.run_info.get("start_utc", ""), "status": res["status"],
             "reason": res["reason"], "duration_s": float(rec.duration_s), "seed": rec.seed, "finished": rec.finished}
    st = os.stat(path)
    return {"file": path.name, **e, "size_bytes": st.st_size, "mtime_ns": st.st_mtime_ns}


def _load(folder: Path) -> dict[str, dict]:
    try:
        data = json.loads((folder / INDEX_NAME).read_text())
        return {e["file"]: e for e in data.get("recordings", [])}
    except (OSError, ValueError, KeyError, TypeError):
        return {}


def _save(folder: Path, entries: dict[str, dict]) -> None:
    rows = sorted(entries.values(), key=lambda e: (e["date_utc"], e["file"]))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".index", suffix=".json")
    with os.fdopen(fd, "w") as f:
        json.dump({"recordings": rows}, f, indent=1)
    os.chmod(tmp, 0o644)
    os.replace(tmp, folder / INDEX_NAME)  # atomic: a reader never sees half an index


def list_recordings(folder: str | Path = "recordings", *, refresh: bool = True) -> list[dict]:
    """Entries of every ``*.mcap`` in ``folder``, oldest first. Files whose size or time changed
    since they were indexed (or that are new) are re-read; the index file is updated."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    known = _load(folder)
    entries: dict[str, dict] = {}
    changed = False
    for p in sorted(folder.glob("*.mcap")):
        st = p.stat()
        e = known.get(p.name)
        if e is None or (refresh and (e.get("size_bytes") != st.st_size or e.get("mtime_ns") != st.st_mtime_ns)):
            try:
                e = entry_for(p)
            except Exception:  # noqa: BLE001 - a file that is not a recording at all
                continue
            changed = True
        entries[p.name] = e
    if changed or set(entries) != set(known):
        try:
            _save(folder, entries)
        except OSError:
            pass
    return sorted(entries.values(), key=lambda e: (e["date_utc"], e["file"]))


def update_index(folder: str | Path, path: str | Path) -> dict:
    """Add or refresh one recording's entry (called when a run's file is finished)."""
    folder = Path(folder)
    entries = _load(folder)
    e = entry_for(path)
    entries[e["file"]] = e
    _save(folder, entries)
    return e


__all__ = ["INDEX_NAME", "entry_for", "list_recordings", "update_index"]
