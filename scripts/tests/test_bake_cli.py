# SPDX-License-Identifier: GPL-3.0-or-later
"""`coverbal bake` end to end (docs/batch.md), on the build's `coverbal` binary and a real Blender: shots made here
in a hermetic headless Blender and linked with the add-on's own Link operator (nothing baked), baked by Blender
processes the command starts itself, with the add-on found in the build tree (nothing installed).

Checked: the issue's "done when" run (two good shots baked into the output folder with their wrists keyed, the
sources byte-identical, the broken file failed by name, exit 1, a report that validates against
docs/bake-report.schema.json), the up-to-date skip and --force, --in-place with its .blend1, --progress json, usage
errors (exit 2, nothing started), a Blender that cannot be started, a missing and a corrupt model, a link whose
sound file is missing, the other bad inputs of the issue (not a .blend, empty, missing, no links, armature or
strip gone, a sound file that is not sound), a Blender that crashes or hangs in the middle of a batch (that file
fails, a new Blender bakes the rest), Ctrl-C (130, no report, no temporary or half-written file, no Blender left
running)."""
import json
import os
import re
import shutil
import signal
import subprocess
import time

import pytest

import farm_support as fs
import repo

SCHEMA = os.path.join(repo.ROOT, "docs", "bake-report.schema.json")
TEMP_MARK = ".coverbal-tmp-"


@pytest.fixture(scope="module")
def tools():
    try:
        return fs.blender(), fs.coverbal()
    except fs.Unavailable as e:
        pytest.skip(str(e))


@pytest.fixture(scope="module")
def area(tmp_path_factory, tools):
    """Shots a (3 s of speech), b (4 s), broken.blend; nosound/ holds a shot whose sound file was deleted."""
    root = tmp_path_factory.mktemp("bake_cli")
    shots = root / "shots"
    made = fs.make_shots(str(shots), ["a:3", "b:4"], str(root / "env_make"))
    (shots / "broken.blend").write_bytes(b"BLENDER-v304" + b"\0" * 200)  # a header and nothing behind it
    fs.make_shots(str(root / "nosound"), ["mute:2"], str(root / "env_make"))
    os.remove(root / "nosound" / os.path.basename(fs.SPEECH))
    return {"root": root, "a": made[0], "b": made[1], "broken": str(shots / "broken.blend"),
            "nosound": str(root / "nosound" / "mute.blend")}


def bake_env(root):
    """coverbal bake's environment: hermetic Blender folders; no COVERBAL_ADDON_DIR or COVERBAL_MODULE_DIR, so
    the binary must find the add-on and the module of its own build tree."""
    env = fs.hermetic_env(str(root))
    env.pop("COVERBAL_ADDON_DIR", None)
    env.pop("COVERBAL_MODULE_DIR", None)
    return env


def bake(area, *args, env_name="env_bake", timeout=600):
    env = bake_env(area["root"] / env_name)
    proc = subprocess.run([fs.coverbal(), "bake"] + [str(a) for a in args], env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, universal_newlines=True, errors="replace", timeout=timeout)
    return proc


def validate(report):
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.validate(report, fs.read_json(SCHEMA))


def by_name(report):
    return {os.path.basename(f["file"]): f for f in report["files"]}


def leftovers(folder):
    return [n for n in os.listdir(folder) if TEMP_MARK in n or n.endswith("@")]


@pytest.fixture(scope="module")
def done_when(area):
    """The issue's run: coverbal bake a.blend b.blend broken.blend --output-dir out --jobs 2 --report r.json."""
    sources = {p: fs.sha256(p) for p in (area["a"], area["b"], area["broken"])}
    out, report = area["root"] / "out", area["root"] / "r.json"
    proc = bake(area, area["a"], area["b"], area["broken"], "--output-dir", out, "--jobs", 2, "--report", report)
    return {"proc": proc, "out": out, "report": report, "sources": sources}


def test_done_when_two_good_shots_baked_and_the_broken_one_named(area, done_when):
    proc, out = done_when["proc"], done_when["out"]
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "baked 2, skipped 0, failed 1 of 3 files" in proc.stdout
    assert area["broken"] in proc.stderr  # failures are printed in every progress mode but json
    assert {p: fs.sha256(p) for p in done_when["sources"]} == done_when["sources"], "a source was modified"
    assert sorted(os.listdir(out)) == ["a.blend", "b.blend"]  # no broken.blend, no temporary file
    report = fs.read_json(done_when["report"])
    validate(report)
    assert [f["file"] for f in report["files"]] == [area["a"], area["b"], area["broken"]]
    assert report["summary"] == {"files": 3, "ok": 2, "failed": 1, "skipped": 0, "links": 2}
    assert report["jobs"] == 2 and report["mode"] == "output-dir" and report["output_dir"] == str(out)
    assert re.fullmatch(r"\d+\.\d+\.\d+", report["blender"]["version"])
    files = by_name(report)
    broken = files["broken.blend"]
    assert broken["status"] == "failed" and broken["output"] is None and broken["links"] == []
    assert broken["error"].startswith(area["broken"] + ": ")
    for name in ("a.blend", "b.blend"):
        entry = files[name]
        assert entry["status"] == "ok" and entry["error"] is None and entry["output"] == str(out / name), entry
        (link,) = entry["links"]
        assert (link["scene"], link["armature"], link["strip"], link["status"]) == ("Scene", "Ada", "Interview", "ok")
        assert link["frame_count"] == link["frames"][1] - link["frames"][0] + 1 > 0
        assert 0 <= link["gesture_share"] <= 1 and link["action"]
    # b plays 4 s of speech, a 3 s, at 24 fps (farm_make_scenes trims the strips)
    assert files["a.blend"]["links"][0]["frame_count"] == 72 and files["b.blend"]["links"][0]["frame_count"] == 96
    keyed = fs.wrists([str(out / "a.blend"), str(out / "b.blend"), area["a"]], bake_env(area["root"] / "env_check"))
    for name in ("a.blend", "b.blend"):
        w, link = keyed[str(out / name)], files[name]["links"][0]
        assert w["action"] == link["action"] and w["curves"] >= 6, w
        assert w["keys"] >= link["frame_count"] and w["motion"] > 1e-3, w
    assert keyed[area["a"]]["action"] is None  # the source is still unbaked


RENDER_CHECK = """
# A render node's view of a baked file: no Coverbal here, only Blender. Boxes go on the arm bones (the shots'
# armature has no mesh); frames inside and outside a span of the track render with the sequencer on (as F12 and
# a farm do) and off (the scene alone), and must be the same picture.
import bpy, json, sys
import numpy as np
path, folder = sys.argv[sys.argv.index("--") + 1:]
bpy.ops.wm.open_mainfile(filepath=path)
scene = bpy.context.scene
arm = bpy.data.objects["Ada"]
for name in ("Spine2", "RightForeArm", "RightHand", "LeftForeArm", "LeftHand"):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([(x, y, z) for x in (-.05, .05) for y in (-.1, .1) for z in (-.05, .05)], [],
                     [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)])
    box = bpy.data.objects.new(name, mesh)
    scene.collection.objects.link(box)
    box.parent, box.parent_type, box.parent_bone = arm, 'BONE', name
cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
scene.collection.objects.link(cam)
cam.location, cam.rotation_euler = (0, -3.0, 1.2), (1.5708, 0, 0)
scene.camera = cam
scene.render.engine = 'BLENDER_WORKBENCH'
scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 96, 72, 100
ed = scene.sequence_editor
strips = list(ed.strips_all if hasattr(ed, "strips_all") else ed.sequences_all)
spans = [s for s in strips if "coverbal_label" in s]
frames = {}
if spans:
    frames["inside"] = (spans[0].frame_final_start + spans[0].frame_final_end) // 2
    inside = lambda f: any(s.frame_final_start <= f < s.frame_final_end for s in spans)
    frames["outside"] = next((f for f in range(scene.frame_start, scene.frame_end) if not inside(f)), None)
result = {"types": sorted({s.type for s in spans}), "frames": frames, "same": {}, "character": {}}
boxes = [o for o in scene.objects if o.type == 'MESH']
for where, frame in frames.items():
    pictures = []
    for sequencer, hidden in ((True, False), (False, False), (False, True)):
        scene.render.use_sequencer = sequencer
        for box in boxes:
            box.hide_render = hidden
        scene.frame_set(frame)
        scene.render.filepath = "%s/%s_%d_%d.png" % (folder, where, sequencer, hidden)
        bpy.ops.render.render(write_still=True)
        image = bpy.data.images.load(scene.render.filepath)
        pictures.append(np.array(image.pixels[:]))
    result["same"][where] = bool(np.array_equal(pictures[0], pictures[1]))
    result["character"][where] = not bool(np.array_equal(pictures[1], pictures[2]))  # it shows: hiding it shows
print("RENDER " + json.dumps(result))
"""


def test_a_baked_file_renders_the_character_on_a_node_without_coverbal(area, done_when, tmp_path):
    """A farm renders what coverbal bake saved with a Blender that has no Coverbal: the gesture track's spans
    must not replace the picture (they used to be colour strips, which the sequencer renders instead)."""
    baked = str(done_when["out"] / "a.blend")
    env = fs.hermetic_env(str(area["root"] / "env_render_node"))
    env.pop("COVERBAL_MODULE_DIR", None)
    proc = subprocess.run([fs.blender(), "-b", "--factory-startup", "--python-exit-code", "1", "--python-expr",
                           RENDER_CHECK, "--", baked, str(tmp_path)], env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, universal_newlines=True, errors="replace", timeout=300)
    assert proc.returncode == 0 and "Traceback" not in proc.stdout, proc.stdout[-3000:]
    (line,) = [ln for ln in proc.stdout.splitlines() if ln.startswith("RENDER ")]
    result = json.loads(line[len("RENDER "):])
    assert result["types"] == ["SOUND"] and set(result["frames"]) == {"inside", "outside"}, result
    assert result["same"] == {"inside": True, "outside": True}, result
    assert result["character"] == {"inside": True, "outside": True}, result  # the picture has the character in it


def test_rerun_skips_what_is_up_to_date_and_force_bakes_again(area, done_when):
    out, report = done_when["out"], area["root"] / "r2.json"
    before = {n: (fs.sha256(out / n), os.stat(out / n).st_mtime_ns) for n in ("a.blend", "b.blend")}
    proc = bake(area, area["a"], area["b"], "--output-dir", out, "--jobs", 2, "--report", report)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "baked 0, skipped 2, failed 0 of 2 files" in proc.stdout
    r = fs.read_json(report)
    validate(r)
    first = by_name(fs.read_json(done_when["report"]))
    for name, entry in by_name(r).items():
        assert entry["status"] == "skipped" and entry["output"] == str(out / name)
        (link,) = entry["links"]
        assert link["status"] == "skipped" and link["action"] == first[name]["links"][0]["action"]
        assert link["frame_count"] == first[name]["links"][0]["frame_count"]
    assert {n: (fs.sha256(out / n), os.stat(out / n).st_mtime_ns) for n in before} == before, "a skip wrote"

    # another --seed changes the result: a bakes again (and b, not named, is not touched)
    proc = bake(area, area["a"], "--output-dir", out, "--seed", 7, "--report", report)
    assert proc.returncode == 0 and "baked 1, skipped 0" in proc.stdout, proc.stdout + proc.stderr
    assert by_name(fs.read_json(report))["a.blend"]["links"][0]["seed"] == 7
    assert fs.sha256(out / "a.blend") != before["a.blend"][0]

    # --force bakes up-to-date files; --progress json streams the report's records
    proc = bake(area, area["a"], area["b"], "--output-dir", out, "--jobs", 2, "--report", report, "--force",
                "--progress", "json")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "baked 2, skipped 0, failed 0 of 2 files" in proc.stdout
    lines = [json.loads(line) for line in proc.stderr.splitlines() if line.strip()]  # every line is JSON
    records = [x for x in lines if "type" in x]
    assert [x["type"] for x in records].count("link") == 2 and records[-1]["type"] == "summary"
    final = fs.read_json(report)
    validate(final)
    assert sorted((x for x in records if x["type"] == "file"), key=lambda x: x["file"]) == final["files"]
    links = [x for x in records if x["type"] == "link"]
    assert sorted(links, key=lambda x: x["file"]) == [f["links"][0] for f in final["files"]]
    for f in final["files"]:  # a link record comes before its file's record
        assert records.index(f["links"][0]) < records.index(f)
    summary = dict(final["summary"], type="summary", report=str(report))
    assert records[-1] == summary
    assert all(set(x) <= {"progress", "stage", "log"} for x in lines if "type" not in x)


def test_in_place_keeps_the_previous_version_as_blend1(area, tools):
    folder = area["root"] / "inplace"
    folder.mkdir()
    shot = folder / "a.blend"
    shutil.copyfile(area["a"], shot)
    shutil.copyfile(os.path.join(os.path.dirname(area["a"]), os.path.basename(fs.SPEECH)),
                    folder / os.path.basename(fs.SPEECH))  # the strip's //relative sound
    original = fs.sha256(shot)
    proc = bake(area, shot, "--in-place", "--report", folder / "r.json")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    r = fs.read_json(folder / "r.json")
    validate(r)
    assert r["mode"] == "in-place" and r["output_dir"] is None
    assert r["files"][0]["status"] == "ok" and r["files"][0]["output"] == str(shot)
    assert fs.sha256(str(shot) + "1") == original and fs.sha256(shot) != original
    assert leftovers(folder) == []
    w = fs.wrists([str(shot)], bake_env(area["root"] / "env_check"))[str(shot)]
    assert w["action"] == r["files"][0]["links"][0]["action"] and w["motion"] > 1e-3
    baked = fs.sha256(shot)
    proc = bake(area, shot, "--in-place", "--report", folder / "r.json")
    assert proc.returncode == 0 and "baked 0, skipped 1" in proc.stdout, proc.stdout + proc.stderr
    assert fs.sha256(shot) == baked and fs.sha256(str(shot) + "1") == original


@pytest.mark.parametrize("args,message", [
    ([], "expected one or more SCENE.blend files"),
    (["{a}"], "give exactly one of --output-dir DIR and --in-place"),
    (["{a}", "--in-place", "--output-dir", "{out}"], "give exactly one of"),
    (["{a}", "--output-dir", "{out}", "--jobs", "0"], "--jobs must be between 1 and 256"),
    (["{a}", "--output-dir", "{out}", "--seed", "-1"], "--seed must be >= 0"),
    (["{a}", "--output-dir", "{out}", "--timeout", "0"], "--timeout must be > 0"),
    (["{a}", "--output-dir", "{out}", "--progress", "loud"], "loud"),
    (["{a}", "--output-dir", "{out}", "--no-such-option"], "no-such-option"),
    (["{a}", "{a}", "--output-dir", "{out}"], "is given twice"),
    (["{a}", "--output-dir", "{shots}"], "would be saved over itself"),
    (["{a}", "{other_a}", "--output-dir", "{out}"], "would both be saved as"),
    (["{a}", "--output-dir", "{out}", "--report", "{a}"], "is one of the .blend files"),
])
def test_usage_errors_exit_2_and_start_nothing(area, args, message):
    names = {"a": area["a"], "shots": os.path.dirname(area["a"]), "out": str(area["root"] / "usage_out"),
             "other_a": str(area["root"] / "elsewhere" / "a.blend"), "report": str(area["root"] / "usage.json")}
    argv = [a.format(**names) for a in args]
    if "--report" not in argv:
        argv += ["--report", names["report"]]
    before = fs.sha256(area["a"])
    proc = bake(area, *argv, env_name="env_usage")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert message in proc.stderr
    assert not os.path.exists(names["out"]) and not os.path.exists(names["report"])
    assert fs.sha256(area["a"]) == before


def test_a_blender_that_cannot_be_started(area, tmp_path):
    out = tmp_path / "out"
    # not there at all
    proc = bake(area, area["a"], area["b"], "--output-dir", out, "--report", tmp_path / "r1.json",
                "--blender", tmp_path / "no-blender")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    r = fs.read_json(tmp_path / "r1.json")
    validate(r)
    assert r["blender"]["version"] is None and r["summary"]["failed"] == 2
    for f in r["files"]:
        assert f["error"] == "%s: cannot start Blender %s: no such file" % (f["file"], tmp_path / "no-blender")
    # there, but it dies before the driver is ready (its last words are quoted); --jobs 2: both tried
    fake = tmp_path / "blender"
    fake.write_text("#!/bin/sh\necho 'Error: libGL.so.1: cannot open shared object file'\nexit 3\n")
    fake.chmod(0o755)
    start = time.monotonic()
    proc = bake(area, area["a"], area["b"], "--output-dir", out, "--jobs", 2, "--report", tmp_path / "r2.json",
                "--blender", fake)
    assert proc.returncode == 1 and time.monotonic() - start < 30, proc.stdout + proc.stderr
    r = fs.read_json(tmp_path / "r2.json")
    validate(r)
    assert [f["status"] for f in r["files"]] == ["failed", "failed"]
    for f in r["files"]:
        assert f["error"].startswith(f["file"] + ": Blender %s could not start the Coverbal driver" % fake)
        assert "exit code 3" in f["error"] and "libGL.so.1" in f["error"]
    # not executable
    fake.chmod(0o644)
    proc = bake(area, area["a"], "--output-dir", out, "--report", tmp_path / "r3.json", "--blender", fake)
    assert proc.returncode == 1
    assert "not an executable file" in fs.read_json(tmp_path / "r3.json")["files"][0]["error"]
    assert not os.path.exists(out) or os.listdir(out) == []


@pytest.mark.parametrize("model", ["missing", "corrupt"])
def test_a_missing_or_corrupt_model_fails_the_file_naming_the_model(area, tmp_path, model):
    path = tmp_path / "model.cvb"
    if model == "corrupt":
        path.write_bytes(b"CVBM" + os.urandom(300))
    out = tmp_path / "out"
    proc = bake(area, area["a"], "--output-dir", out, "--model", path, "--report", tmp_path / "r.json")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    r = fs.read_json(tmp_path / "r.json")
    validate(r)
    (f,) = r["files"]
    (link,) = f["links"]
    assert f["status"] == "failed" and link["status"] == "failed" and f["output"] is None
    assert str(path) in link["error"] and f["error"].startswith(area["a"] + ": ") and str(path) in f["error"]
    assert not os.path.exists(out / "a.blend") and leftovers(out) == []


def test_a_link_whose_sound_is_missing_fails_by_name_and_the_others_are_baked(area, tmp_path):
    out = tmp_path / "out"
    proc = bake(area, area["nosound"], area["a"], "--output-dir", out, "--jobs", 2, "--report", tmp_path / "r.json")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    r = fs.read_json(tmp_path / "r.json")
    validate(r)
    mute, a = r["files"]
    assert a["status"] == "ok" and os.path.exists(out / "a.blend")
    assert mute["status"] == "failed" and mute["output"] is None and not os.path.exists(out / "mute.blend")
    (link,) = mute["links"]
    assert link["status"] == "failed" and link["armature"] == "Ada" and link["strip"] == "Interview"
    assert os.path.basename(fs.SPEECH) in link["error"], link["error"]
    assert mute["error"].startswith(area["nosound"] + ": 1 of 1 links failed: Scene/Ada:Interview: ")


@pytest.mark.parametrize("when", ["starting", "saving"])
def test_ctrl_c_stops_every_blender_and_leaves_no_half_written_output(area, tmp_path, when):
    """SIGINT while the Blenders start (before any record), or once the first link is generated (its file is
    being saved, the other still generating). Files the interrupt must find unbaked wait before they are opened
    until the test says (it never does): every shot when starting, the last two when saving, so the verdict does
    not depend on how fast this machine bakes."""
    out, report = tmp_path / "out", tmp_path / "r.json"
    env_root = area["root"] / ("env_interrupt_" + when)
    env = bake_env(env_root)
    shots = [area["a"], area["b"]]
    for name in ("c", "d"):  # two more, so that files are still to bake when the first link is done
        shutil.copyfile(area["a"], tmp_path / (name + ".blend"))
        shots.append(str(tmp_path / (name + ".blend")))
    shutil.copyfile(fs.SPEECH, tmp_path / os.path.basename(fs.SPEECH))
    gated = [os.path.basename(p) for p in (shots if when == "starting" else shots[2:])]
    gate = fs.GatedBlender(tmp_path / "gate", gated)
    proc = subprocess.Popen([fs.coverbal(), "bake"] + shots + ["--output-dir", str(out), "--jobs", "2",
                             "--report", str(report), "--progress", "json", "--force", "--blender", gate.path],
                            env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, universal_newlines=True,
                            start_new_session=True)  # its own process group, as a shell's foreground job
    seen = []
    try:
        if when == "starting":
            deadline = time.monotonic() + 60
            while len(fs.processes_in(env_root, "blender")) < 2 and time.monotonic() < deadline:
                time.sleep(0.05)
        else:
            for line in proc.stderr:
                seen.append(line)
                if json.loads(line).get("type") == "link":
                    break
        assert fs.processes_in(env_root, "blender"), "no Blender was running"
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the terminal signals the foreground process group
        rest_out, rest_err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, "".join(seen) + rest_err
    assert "interrupted" in rest_err and "no report written" in rest_err
    assert not os.path.exists(report)
    assert fs.processes_in(env_root) == [], "a Blender outlived the interrupt"
    if when == "starting":
        assert not os.path.exists(out) or os.listdir(out) == []
    assert leftovers(out) == []
    saved = [str(out / n) for n in sorted(os.listdir(out))]
    if saved:  # whatever was saved before the interrupt is whole: Blender opens it and its wrists are keyed
        keyed = fs.wrists(saved, bake_env(area["root"] / "env_check"))
        assert all(keyed[p]["action"] and keyed[p]["motion"] > 1e-3 for p in saved), keyed


VARIANTS = """
import bpy, sys
source, folder = sys.argv[sys.argv.index("--") + 1:]
for name, change in [("noarm", "arm"), ("nostrip", "strip"), ("nolinks", "links")]:
    bpy.ops.wm.open_mainfile(filepath=source)
    scene = bpy.context.scene
    if change == "arm":
        bpy.data.objects.remove(bpy.data.objects["Ada"])
    elif change == "strip":
        scene.sequence_editor.sequences.remove(scene.sequence_editor.sequences_all["Interview"])
    else:
        scene.coverbal.links.clear()
    bpy.ops.wm.save_as_mainfile(filepath=folder + "/" + name + ".blend", copy=True)
"""


def test_bad_inputs_each_fail_naming_the_file_and_the_others_are_baked(area, tmp_path):
    shots = tmp_path / "shots"
    shots.mkdir()
    env = bake_env(area["root"] / "env_variants")
    shutil.copyfile(fs.SPEECH, shots / os.path.basename(fs.SPEECH))
    # The add-on's folder goes on sys.path from inside the script: a Blender may ignore PYTHONPATH (Debian 13's
    # runs Python with -E: sys.flags.ignore_environment is 1).
    setup = "import sys; sys.path.insert(0, %r)\nimport coverbal; coverbal.register()\n" % repo.ADDON
    proc = subprocess.run([fs.blender(), "-b", "--factory-startup", "--python-exit-code", "1", "--python-expr",
                           setup + VARIANTS, "--", area["a"], str(shots)],
                          env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          universal_newlines=True, timeout=300)
    assert proc.returncode == 0 and "Traceback" not in proc.stdout, proc.stdout[-3000:]
    noise = tmp_path / "noise"  # a shot whose sound file is not sound
    noise.mkdir()
    shutil.copyfile(area["a"], noise / "noise.blend")
    (noise / os.path.basename(fs.SPEECH)).write_bytes(os.urandom(4000))
    (shots / "notes.blend").write_text("not a Blender file\n")
    (shots / "empty.blend").write_bytes(b"")
    shutil.copyfile(area["a"], shots / "good.blend")
    expected = {  # file -> what its error says after "FILE: "
        "noarm.blend": "1 of 1 links failed: Scene/(no armature):Interview: ",
        "nostrip.blend": "1 of 1 links failed: Scene/Ada:Interview: ",
        "nolinks.blend": "no scene has a speech link",
        "noise.blend": "1 of 1 links failed: Scene/Ada:Interview: ",
        "notes.blend": "Blender cannot open it: ",
        "empty.blend": "Blender cannot open it: ",
        "missing.blend": "file not found",
    }
    inputs = [str(shots / n) for n in expected if n != "noise.blend"] + [str(noise / "noise.blend"),
                                                                        str(shots / "good.blend")]
    out = tmp_path / "out"
    proc = bake(area, *inputs, "--output-dir", out, "--jobs", 2, "--report", tmp_path / "r.json", timeout=300)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    r = fs.read_json(tmp_path / "r.json")
    validate(r)
    assert [f["file"] for f in r["files"]] == inputs
    files = by_name(r)
    assert files.pop("good.blend")["status"] == "ok"
    for name, f in files.items():
        assert f["status"] == "failed" and f["error"].startswith(f["file"] + ": " + expected[name]), f
    assert "sound strip 'Interview' not found" in files["nostrip.blend"]["error"]
    assert os.path.basename(fs.SPEECH) in files["noise.blend"]["error"]
    assert sorted(os.listdir(out)) == ["good.blend"]


def crashing_blender(folder, action):
    """A `blender` that runs the real one but, the first time only, is killed (SIGKILL) or frozen (SIGSTOP) once
    the output folder holds a baked file: a crash or a hang in the middle of a batch."""
    path = folder / "blender"
    mark = folder / "first_done"
    signal_name = {"crash": "KILL", "hang": "STOP"}[action]
    path.write_text("""#!/bin/sh
if [ ! -e {mark} ]; then
  touch {mark}
  (while [ -z "$(ls {out} 2>/dev/null | grep '[.]blend$')" ]; do sleep 0.02; done; kill -{sig} $$) &
fi
exec {blender} "$@"
""".format(mark=mark, out=folder / "out", sig=signal_name, blender=fs.blender()))
    path.chmod(0o755)
    return path


@pytest.mark.parametrize("action", ["crash", "hang"])
def test_a_blender_that_crashes_or_hangs_fails_one_file_and_a_new_one_bakes_the_rest(area, tmp_path, action):
    shots = []
    for i in range(5):
        shutil.copyfile(area["a"], tmp_path / ("s%d.blend" % i))
        shots.append(str(tmp_path / ("s%d.blend" % i)))
    shutil.copyfile(fs.SPEECH, tmp_path / os.path.basename(fs.SPEECH))
    blender = crashing_blender(tmp_path, action)
    env_root = area["root"] / ("env_" + action)
    proc = subprocess.run([fs.coverbal(), "bake"] + shots + ["--output-dir", str(tmp_path / "out"), "--report",
                                                             str(tmp_path / "r.json"), "--blender", str(blender),
                                                             "--timeout", "10"],
                          env=bake_env(env_root), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          universal_newlines=True, timeout=300)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    r = fs.read_json(tmp_path / "r.json")
    validate(r)
    failed = [f for f in r["files"] if f["status"] == "failed"]
    assert len(failed) == 1 and r["summary"]["ok"] == 4, r["files"]
    why = ("Blender stopped (killed by signal 9" if action == "crash" else
           "no word from Blender for 10 s (--timeout) while baking it")
    assert failed[0]["error"].startswith(failed[0]["file"] + ": " + why), failed[0]["error"]
    assert leftovers(tmp_path / "out") == []
    assert fs.processes_in(env_root) == []
