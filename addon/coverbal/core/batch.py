# SPDX-License-Identifier: GPL-3.0-or-later
"""The bpy-free half of batch baking (`coverbal bake`, docs/batch.md): the driver's options, the report's
records and envelope (format "coverbal-bake-report", version 1), where outputs and temporary files go, file
hashes and the up-to-date rule. blender/batch.py runs the bakes inside Blender with these."""
import argparse
import datetime
import hashlib
import json
import os

from . import version

REPORT_FORMAT = "coverbal-bake-report"
REPORT_VERSION = 1
RECORD_VERSION = 1            # of the scene property below
SCENE_RECORD_KEY = "coverbal_bake"  # scene custom property: what the last batch bake of the scene was made from
EDITED_TRACKS = 'ASK'         # Bake All from a script: an edited gesture track is kept, with a warning
TEMP_MARK = ".coverbal-tmp-"  # in the names of temporary saves (".<name>.coverbal-tmp-<tag>.blend")


class UsageError(ValueError):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def parse_args(argv):
    """The driver's options (the same as coverbal bake's, plus --serve/--fd for coverbal bake itself)."""
    p = _Parser(prog="batch.py", add_help=False)
    p.add_argument("files", nargs="*")
    p.add_argument("--output-dir")
    p.add_argument("--in-place", action="store_true")
    p.add_argument("--link", action="append", default=[])
    p.add_argument("--model")
    p.add_argument("--seed", type=int)
    p.add_argument("--force", action="store_true")
    p.add_argument("--report")
    p.add_argument("--serve", action="store_true", help="read tasks (JSON lines) on stdin: coverbal bake")
    p.add_argument("--fd", type=int, default=3, help="where --serve writes its records")
    a = p.parse_args(argv)
    if bool(a.output_dir) == bool(a.in_place):
        raise UsageError("give exactly one of --output-dir DIR and --in-place")
    if a.seed is not None and a.seed < 0:
        raise UsageError("--seed must be >= 0")
    if a.output_dir:
        a.output_dir = os.path.abspath(a.output_dir)
    if a.model:
        a.model = os.path.abspath(a.model)
    a.files = [os.path.abspath(f) for f in a.files]
    return a


def link_selected(filters, armature, strip):
    """Does a link (armature object name, strip name) match --link ARMATURE[:STRIP] (any of them; none: all)?
    Whole names are compared, so names holding ':' work."""
    if not filters:
        return True
    return any(f == armature or f == "%s:%s" % (armature, strip) for f in filters)


def output_path(source, output_dir):
    """DIR/<same name>.blend, or the source itself (in place)."""
    return os.path.join(output_dir, os.path.basename(source)) if output_dir else source


def temp_path(target, tag):
    """A temporary save next to target (same folder: renamed over it atomically; relative paths stay right)."""
    folder, name = os.path.split(target)
    stem = name[:-len(".blend")] if name.endswith(".blend") else name
    return os.path.join(folder, ".%s%s%s.blend" % (stem, TEMP_MARK, tag))


def backup_path(target):
    """Blender's own backup name for a saved-over file: x.blend -> x.blend1."""
    return target + "1"


_hashes = {}


def sha256_file(path):
    """Hex SHA-256 of a file's content (cached while its size and time are unchanged), None if unreadable."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    key = (path, st.st_size, st.st_mtime_ns)
    if key in _hashes:
        return _hashes[key]
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return None
    _hashes[key] = h.hexdigest()
    return _hashes[key]


def digest(value):
    """A stable hash of JSON-able data (dict keys sorted)."""
    return hashlib.sha256(json.dumps(value, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def settings_of(options):
    """The options that change a bake's result (so a change re-bakes)."""
    return {"model": options.model, "seed": options.seed, "links": sorted(options.link)}


# ---- records ------------------------------------------------------------------------------------------

def link_record(file, scene, armature, strip, status="ok", error=None, warnings=(), frames=None, gesture_share=None,
                action=None, seed=None, model=None, seconds=0.0):
    return {"type": "link", "file": file, "scene": scene, "armature": armature, "strip": strip, "status": status,
            "error": error, "warnings": list(warnings), "frames": list(frames) if frames is not None else None,
            "frame_count": (frames[1] - frames[0] + 1) if frames is not None else None,
            "gesture_share": gesture_share, "action": action, "seed": seed, "model": model,
            "seconds": round(float(seconds), 3)}


def file_record(file, status="failed", output=None, error=None, warnings=(), seconds=0.0, links=()):
    return {"type": "file", "file": file, "status": status, "output": output, "error": error,
            "warnings": list(warnings), "seconds": round(float(seconds), 3), "links": list(links)}


def summary(files):
    out = {"files": len(files), "ok": 0, "failed": 0, "skipped": 0, "links": 0}
    for f in files:
        out[f["status"]] += 1
        out["links"] += sum(1 for link in f["links"] if link["status"] == "ok")
    return out


def report(files, options, blender_path, blender_version, started, seconds, jobs=1):
    """The whole report (docs/batch.md, docs/bake-report.schema.json)."""
    return {"format": REPORT_FORMAT, "version": REPORT_VERSION, "coverbal": coverbal_version(),
            "blender": {"path": blender_path, "version": blender_version},
            "started": datetime.datetime.fromtimestamp(started, datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "seconds": round(float(seconds), 3), "jobs": jobs,
            "mode": "in-place" if options.in_place else "output-dir", "output_dir": options.output_dir or None,
            "options": {"links": list(options.link), "model": options.model, "seed": options.seed,
                        "force": bool(options.force)},
            "summary": summary(files), "files": files}


def write_json_atomically(path, value):
    path = os.path.abspath(path)
    tmp = temp_path(path, "%d" % os.getpid())
    with open(tmp, "w") as fh:
        json.dump(value, fh, indent=1)
        fh.write("\n")
    os.replace(tmp, path)


def coverbal_version():
    return version.version_text()


# ---- up to date ---------------------------------------------------------------------------------------

def scene_record(mode, source_sha256, options, inputs, links):
    """What a scene's last batch bake was made from. inputs: {path: sha256} of its sound and model files;
    links: {link uid: {"signature": state digest after the bake, "record": its link record}}."""
    return {"version": RECORD_VERSION, "coverbal": coverbal_version(), "mode": mode,
            "source_sha256": source_sha256, "settings": settings_of(options), "inputs": inputs, "links": links}


def record_current(record, mode, source_sha256, options, uids, states=None):
    """True when the stored record says the bake is up to date: same Coverbal, mode, options, the same links
    (uids), every input file with the same content, and (output-dir) the same source bytes or (in place)
    each link's state digest unchanged (states: {uid: digest})."""
    if not isinstance(record, dict) or record.get("version") != RECORD_VERSION:
        return False
    if record.get("coverbal") != coverbal_version() or record.get("mode") != mode:
        return False
    if record.get("settings") != settings_of(options) or set(record.get("links", {})) != set(uids):
        return False
    if any(sha256_file(path) != sha for path, sha in record.get("inputs", {}).items()):
        return False
    if mode == "output-dir":
        return source_sha256 is not None and record.get("source_sha256") == source_sha256
    return all(record["links"][uid].get("signature") == states.get(uid) for uid in uids)
