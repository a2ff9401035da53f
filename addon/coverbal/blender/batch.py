# SPDX-License-Identifier: GPL-3.0-or-later
"""Batch baking inside a headless Blender: the driver of `coverbal bake` (docs/batch.md).

Run by Blender as a script, from the add-on's own folder (no installation or enabling needed):

    blender -b [shot.blend] --factory-startup --python-exit-code 1 --python .../coverbal/blender/batch.py -- \
        [FILE.blend ...] (--output-dir DIR | --in-place) [--link ARMATURE[:STRIP]] [--model M] [--seed N]
        [--force] [--report REPORT.json]

Each file is opened, every speech link of every scene (or the --link ones) goes through Bake All's own steps
(linkbake.plan_links, generate_plans, apply_generated: the same result as Bake All in the sidebar), and the
file is saved to DIR/<same name>.blend or over itself, atomically. `coverbal bake` starts this with --serve:
tasks (JSON lines) on stdin, records (JSON lines) on file descriptor --fd, one Blender for many files.
"""
import os
import sys

if __name__ == "__main__":  # a script of Blender's: import the package from the folder holding coverbal/
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    from coverbal.blender import batch as _batch
    sys.exit(_batch.main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []))

import json  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

from ..core import batch as core, native  # noqa: E402
from . import annotations, bake, links  # noqa: E402

PROGRESS_SECONDS = 0.5  # heartbeat while a file bakes (coverbal bake's --timeout counts silence)


class _Reporter:
    """Stands in for the operator Bake All's steps report to: keeps the warnings (without the 'Coverbal: ')."""

    def __init__(self):
        self.warnings = []

    def report(self, level, message):
        if 'WARNING' in level or 'ERROR' in level:
            self.warnings.append(message[len("Coverbal: "):] if message.startswith("Coverbal: ") else message)


def _blender_message(error):
    text = str(error).strip()
    return text[len("Error: "):] if text.startswith("Error: ") else text


def _open(path):
    bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)


def _selected(options):
    """[(scene, [links])] of the open file: the links --link selects, scene by scene (scenes without any left
    out), and every link of the file (for the message when none is selected)."""
    out, every = [], []
    for scene in bpy.data.scenes:
        chosen = []
        for link in scene.coverbal.links:
            name = link.armature.name if link.armature is not None else ""
            every.append("%s:%s" % (name or "(no armature)", link.strip))
            if core.link_selected(options.link, name, link.strip):
                chosen.append(link)
        if chosen:
            out.append((scene, chosen))
    return out, every


def link_state(scene, link):
    """Digest of what a link's bake depends on inside the file (the in-place up-to-date rule)."""
    arm = link.armature
    strip = links.find_strip(scene, link)
    channel = links.track_channel(scene, link)
    s = scene.coverbal
    return core.digest({
        "armature": arm.name if arm is not None else None,
        "bones": [b.name for b in arm.data.bones] if arm is not None and arm.type == 'ARMATURE' else [],
        "bone_map": sorted(bake.bone_map_of(arm).items()) if arm is not None else [],
        "strip_uid": link.strip_uid, "strip": strip.name if strip is not None else None,
        "placement": links.placement_signature(strip) if strip is not None else None,
        "seed": int(link.seed), "model": link.model_path, "beat_timing": bool(link.beat_timing),
        "gesture_amount": round(float(link.gesture_amount), 6),
        "fps": [scene.render.fps, scene.render.fps_base], "face_forward": s.face_forward,
        "root_motion": s.root_motion, "plant_legs": s.plant_legs, "bake_mode": s.bake_mode,
        "fit_scene_range": s.fit_scene_range,
        # how poses are decoded: a Coverbal whose default decoding differs bakes the file again
        "decoding": native.load().GenerateOptions().decoding,
        "track": annotations.channel_signature(scene, channel) if channel > 0 else ""})


def _stored_record(scene):
    try:
        return json.loads(scene.get(core.SCENE_RECORD_KEY, ""))
    except (TypeError, ValueError):
        return None


def _up_to_date(options, source, output):
    """The stored link records (status 'skipped') if the output's last bake is current, else None."""
    if not os.path.isfile(output):
        return None
    try:
        _open(output)
    except RuntimeError:
        return None
    mode = "in-place" if options.in_place else "output-dir"
    source_sha = None if options.in_place else core.sha256_file(source)
    selected, _ = _selected(options)
    if not selected:
        return None
    records = []
    for scene, chosen in selected:
        record = _stored_record(scene)
        uids = [link.uid for link in chosen]
        states = {link.uid: link_state(scene, link) for link in chosen} if options.in_place else None
        if not core.record_current(record, mode, source_sha, options, uids, states):
            return None
        for uid in uids:
            stored = dict(record["links"][uid]["record"], status="skipped", seconds=0.0, file=source)
            records.append(stored)
    return records


def _save_atomically(target, temp):
    """Saves the open file to temp next to target, then renames it over target; an existing target becomes
    Blender's usual backup target + '1' first (a hard link, so target never goes missing)."""
    for leftover in (temp, temp + "1", temp + "@"):
        if os.path.exists(leftover):
            os.remove(leftover)
    try:
        bpy.ops.wm.save_as_mainfile(filepath=temp, copy=True, check_existing=False)
        if not os.path.isfile(temp):
            raise RuntimeError("Blender wrote no file")
        if os.path.exists(target):
            backup = core.backup_path(target)
            staged = backup + core.TEMP_MARK + str(os.getpid())
            try:
                os.link(target, staged)
            except OSError:
                import shutil
                shutil.copy2(target, staged)
            os.replace(staged, backup)
        os.replace(temp, target)
    finally:
        for leftover in (temp, temp + "1", temp + "@"):
            if os.path.exists(leftover):
                os.remove(leftover)


def _link_name(scene, armature, strip):
    return "%s/%s:%s" % (scene, armature or "(no armature)", strip or "(no strip)")


def process_file(source, output, temp, options, emit=lambda record: None, heartbeat=lambda stage: None):
    """Bakes one file; returns its file record (never raises). emit(record) gets each link record when done."""
    start = time.perf_counter()
    warnings = []

    def finish(status, error=None, out=None, records=()):
        return core.file_record(source, status, out, error, warnings, time.perf_counter() - start, records)

    try:
        if not os.path.exists(source):
            return finish("failed", "%s: file not found" % source)
        if not os.path.isfile(source):
            return finish("failed", "%s: not a file" % source)
        if not options.in_place and os.path.abspath(output) == os.path.abspath(source):
            return finish("failed", "%s: the output would overwrite the source (use --in-place)" % source)
        ok, problem = native.available()
        if not ok:
            return finish("failed", "%s: %s" % (source, problem))
        heartbeat("checking " + os.path.basename(source))
        if not options.force:
            stored = _up_to_date(options, source, output)
            if stored is not None:
                for r in stored:
                    emit(r)
                return finish("skipped", None, output, stored)
        heartbeat("opening " + os.path.basename(source))
        source_sha = None if options.in_place else core.sha256_file(source)
        try:
            _open(source)
        except RuntimeError as e:
            return finish("failed", "%s: Blender cannot open it: %s" % (source, _blender_message(e)))
        selected, every = _selected(options)
        if not selected:
            if not every:
                return finish("failed", "%s: no scene has a speech link (link an armature to a sound strip "
                                        "first)" % source)
            return finish("failed", "%s: no link matches --link %s (links: %s)"
                          % (source, " --link ".join(options.link), ", ".join(every)))
        records, failures = [], []
        for scene, chosen in selected:
            for link in chosen:
                if options.seed is not None:
                    link.seed = options.seed
                if options.model:
                    link.model_path = options.model
            scene_records = _bake_scene(source, scene, chosen, options, emit, heartbeat, source_sha)
            records += scene_records
            failures += [r for r in scene_records if r["status"] == "failed"]
        baked = len(records) - len(failures)
        saved = None
        if baked:
            heartbeat("saving " + os.path.basename(output))
            try:
                os.makedirs(os.path.dirname(output), exist_ok=True)
                _save_atomically(output, temp)
            except (OSError, RuntimeError) as e:
                return finish("failed", "%s: cannot save %s: %s" % (source, output, _blender_message(e)),
                              None, records)
            saved = output
        if failures:
            what = "; ".join("%s: %s" % (_link_name(r["scene"], r["armature"], r["strip"]), r["error"])
                             for r in failures)
            return finish("failed", "%s: %d of %d links failed: %s" % (source, len(failures), len(records), what),
                          saved, records)
        return finish("ok", None, saved, records)
    except Exception as e:  # a bug: the file fails, the batch goes on; the traceback goes to Blender's output
        traceback.print_exc()
        sys.stdout.flush()
        return finish("failed", "%s: internal error: %s: %s" % (source, type(e).__name__, e))


def _bake_scene(source, scene, chosen, options, emit, heartbeat, source_sha):
    """Bake All's steps over the chosen links of one scene; stores the scene's record. Returns link records."""
    from . import linkbake
    records = []

    def failed(link, error, seconds=0.0, warnings=()):
        r = core.link_record(source, scene.name, link.armature.name if link.armature is not None else None,
                             link.strip or None, "failed", str(error), warnings, seed=int(link.seed),
                             seconds=seconds)
        records.append(r)
        emit(r)

    last = [0.0]

    def progress(fraction, stage=""):
        now = time.monotonic()
        if now - last[0] >= PROGRESS_SECONDS:
            last[0] = now
            heartbeat("%s: %s" % (scene.name, stage))
        return True

    with bpy.context.temp_override(scene=scene):
        context = bpy.context
        plans = linkbake.plan_links(context, chosen, core.EDITED_TRACKS, failed)
        outcomes = linkbake.generate_plans(plans, progress) if plans else []
        stored = {}
        inputs = {}
        for outcome in outcomes:
            reporter = _Reporter()
            linkbake.apply_generated(reporter, context, [outcome], core.EDITED_TRACKS)
            plan = outcome.plan
            _, link = links.find_link(scene, plan.uid)
            if outcome.error is not None:
                r = core.link_record(source, scene.name, plan.armature, plan.request.strip_name, "failed",
                                     str(outcome.error), reporter.warnings, seed=int(plan.request.seed),
                                     model=plan.request.model_path, seconds=outcome.seconds)
                records.append(r)
                emit(r)
                continue
            t = plan.request.timing
            labels = plan.labels if plan.labels is not None else outcome.motion.gesture_labels
            share = float(np.count_nonzero(labels)) / len(labels) if labels is not None and len(labels) else None
            first = int(t.frame_final_start)
            r = core.link_record(source, scene.name, plan.armature, plan.request.strip_name, "ok", None,
                                 reporter.warnings, (first, first + int(t.frame_count) - 1),
                                 round(share, 4) if share is not None else None, outcome.action.name,
                                 int(plan.request.seed), plan.request.model_path, outcome.seconds)
            records.append(r)
            emit(r)
            for path in (plan.request.audio_path, plan.request.model_path):
                if path:
                    inputs[path] = core.sha256_file(path)
            if link is not None:
                stored[link.uid] = {"signature": link_state(scene, link), "record": r}
        if stored:
            mode = "in-place" if options.in_place else "output-dir"
            scene[core.SCENE_RECORD_KEY] = json.dumps(core.scene_record(mode, source_sha, options, inputs, stored))
        elif core.SCENE_RECORD_KEY in scene.keys():
            del scene[core.SCENE_RECORD_KEY]
    return records


# ---- entry points -------------------------------------------------------------------------------------

def _register():
    from .. import register
    if not hasattr(bpy.types.Scene, "coverbal"):
        register()


def _serve(options):
    """coverbal bake's side: a task per line on stdin ({"file", "output", "temp"}), records on options.fd."""
    out = os.fdopen(options.fd, "w", buffering=1)

    def send(record):
        out.write(json.dumps(record) + "\n")
        out.flush()

    ok, problem = native.available()
    send({"event": "ready", "blender": bpy.app.version_string.split()[0], "coverbal": core.coverbal_version(),
          "addon": os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "error": None if ok else problem})
    for line in sys.stdin:
        if not line.strip():
            continue
        task = json.loads(line)
        source = task["file"]

        def heartbeat(stage, source=source):
            send({"event": "progress", "file": source, "stage": stage})
        record = process_file(source, task["output"], task["temp"], options, send, heartbeat)
        send(record)
        sys.stdout.flush()
    return 0


def main(argv):
    """The driver: 0 when every file baked or was up to date, 1 when one failed, 2 for usage errors."""
    try:
        options = core.parse_args(argv)
    except core.UsageError as e:
        print("coverbal bake: %s" % e, file=sys.stderr)
        return 2
    _register()
    if options.serve:
        return _serve(options)
    files = options.files or ([os.path.abspath(bpy.data.filepath)] if bpy.data.filepath else [])
    if not files:
        print("coverbal bake: no .blend file given (and Blender opened none)", file=sys.stderr)
        return 2
    started, t0 = time.time(), time.perf_counter()
    results = []
    for i, source in enumerate(files):
        output = core.output_path(source, options.output_dir)
        record = process_file(source, output, core.temp_path(output, "%d-%d" % (os.getpid(), i)), options)
        results.append(record)
        line = "coverbal bake: %s %s" % (record["status"], source)
        if record["output"]:
            line += " -> %s" % record["output"]
        print(line + (": %s" % record["error"] if record["error"] else ""), flush=True)
    if options.report:
        core.write_json_atomically(options.report, core.report(
            results, options, bpy.app.binary_path, bpy.app.version_string.split()[0], started,
            time.perf_counter() - t0))
    s = core.summary(results)
    print("coverbal bake: baked %d, skipped %d, failed %d of %d files" % (s["ok"], s["skipped"], s["failed"],
                                                                          s["files"]), flush=True)
    return 1 if s["failed"] else 0
