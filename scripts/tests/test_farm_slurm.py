# SPDX-License-Identifier: GPL-3.0-or-later
"""scripts/farm/coverbal_farm.py slurm on a real single-node Slurm cluster that the test starts and stops itself
(munged, slurmctld, slurmd as the current user in a temporary folder: farm_support.SlurmCluster; skipped with
the reason where they are not installed or cannot start): the job array bakes shots made here with the add-on's
Link operator through the build's `coverbal bake`, the gather job merges the task reports into one, a broken shot
is reported failed by name, and a cancelled array (scancel) leaves no half-written output, its shots reported as
failed by the gather job."""
import os
import subprocess
import sys

import pytest

import farm_support as fs
import repo

SCHEMA = os.path.join(repo.ROOT, "docs", "bake-report.schema.json")


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    try:
        fs.blender()
        fs.coverbal()
    except fs.Unavailable as e:
        pytest.skip(str(e))
    root = tmp_path_factory.mktemp("slurm")
    try:
        with fs.SlurmCluster(str(root / "cluster"), cpus=2) as c:
            yield {"cluster": c, "root": root}
    except fs.Unavailable as e:
        pytest.skip("no test Slurm cluster: %s" % e)


@pytest.fixture(scope="module")
def shots(cluster):
    folder = cluster["root"] / "shots"
    made = fs.make_shots(str(folder), ["a:3", "b:4"], str(cluster["root"] / "env_make"))
    broken = folder / "broken.blend"
    broken.write_bytes(b"BLENDER-v304" + b"\0" * 200)
    return made + [str(broken)]


def submit_env(cluster, name):
    """What sbatch passes on to the tasks: hermetic Blender folders, Slurm's configuration; the add-on and the
    module come from the build tree of the coverbal binary."""
    env = fs.hermetic_env(str(cluster["root"] / name))
    env.pop("COVERBAL_ADDON_DIR", None)
    env.pop("COVERBAL_MODULE_DIR", None)
    env["SLURM_CONF"] = cluster["cluster"].env["SLURM_CONF"]
    return env


def farm(cluster, env, *args, timeout=900):
    return subprocess.run([sys.executable, fs.FARM_TOOL, "slurm"] + [str(a) for a in args] +
                          ["--coverbal", fs.coverbal(), "--blender", fs.blender(), "--python", sys.executable],
                          env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, universal_newlines=True,
                          timeout=timeout)


def validate(report):
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.validate(report, fs.read_json(SCHEMA))


def test_job_array_bakes_the_shots_and_the_gather_job_merges_the_reports(cluster, shots):
    a, b, broken = shots
    sources = {p: fs.sha256(p) for p in shots}
    out, work = cluster["root"] / "baked", cluster["root"] / "work"
    env = submit_env(cluster, "env_submit")
    proc = farm(cluster, env, a, b, broken, "--output-dir", out, "--work-dir", work, "--wait")
    logs = {n: open(os.path.join(work, "logs", n), errors="replace").read()
            for n in sorted(os.listdir(work / "logs"))} if (work / "logs").exists() else {}
    assert proc.returncode == 1, (proc.stdout, proc.stderr, logs)
    assert "baked 2, skipped 0, failed 1 of 3 files" in proc.stdout
    assert {p: fs.sha256(p) for p in shots} == sources, "a source shot was modified"
    manifest = fs.read_json(work / "manifest.json")
    assert [p["files"] for p in manifest["parts"]] == [[a], [b], [broken]]  # one array task per shot
    report = fs.read_json(work / "report.json")
    validate(report)
    assert [f["file"] for f in report["files"]] == shots
    assert [p["status"] for p in report["parts"]] == ["ok", "ok", "ok"]
    assert report["summary"] == {"files": 3, "ok": 2, "failed": 1, "skipped": 0, "links": 2}
    entries = {os.path.basename(f["file"]): f for f in report["files"]}
    assert entries["broken.blend"]["status"] == "failed" and entries["broken.blend"]["error"].startswith(broken)
    keyed = fs.wrists([str(out / "a.blend"), str(out / "b.blend")], env)
    for name in ("a.blend", "b.blend"):
        link = entries[name]["links"][0]
        assert entries[name]["output"] == str(out / name)
        w = keyed[str(out / name)]
        assert w["action"] == link["action"] and w["keys"] >= link["frame_count"] > 0 and w["motion"] > 1e-3, w
    assert sorted(os.listdir(out)) == ["a.blend", "b.blend"]
    for part in manifest["parts"]:  # every task's log is where the manifest says
        assert os.path.exists(part["log"]) and "coverbal bake: baked" in open(part["log"]).read()


def test_a_cancelled_array_is_reported_by_the_gather_job(cluster):
    names = ["s%d" % i for i in range(8)]
    shots = fs.make_shots(str(cluster["root"] / "many"), [n + ":3" for n in names], str(cluster["root"] / "env_make"))
    out, work = cluster["root"] / "cancelled", cluster["root"] / "work_cancel"
    env = submit_env(cluster, "env_cancel")
    # Eight shots in one task baked by two Blenders (--jobs 2 from --cpus-per-task 2); the last four wait before
    # they are opened until the test says (it never does), so the array is cancelled while both Blenders are
    # inside a bake however fast this machine is, and the first four were baked by then.
    gated = [n + ".blend" for n in names[4:]]
    gate = fs.GatedBlender(cluster["root"] / "gate_cancel", gated)
    proc = subprocess.Popen([sys.executable, fs.FARM_TOOL, "slurm"] + shots + ["--output-dir", str(out), "--work-dir",
                             str(work), "--shots-per-task", "8", "--cpus-per-task", "2", "--coverbal",
                             fs.coverbal(), "--blender", gate.path, "--python", sys.executable, "--wait"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, universal_newlines=True)
    try:
        gate.wait_for(2, proc=proc)
        manifest = fs.read_json(work / "manifest.json")
        array, log = manifest["array_job"], manifest["parts"][0]["log"]
        assert len(fs.processes_in(cluster["root"] / "env_cancel", "blender")) == 2
        subprocess.run(["scancel", array], env=env, check=True)
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 1, (stdout, stderr)
    report = fs.read_json(work / "report.json")
    validate(report)
    assert report["parts"][0]["status"] == "missing"
    for f in report["files"]:
        assert f["status"] == "failed" and "farm task 0000 wrote no report" in f["error"], f
        assert f["error"].startswith(f["file"] + ": ") and log in f["error"]
    saved = sorted(os.listdir(out)) if out.exists() else []
    assert all(".coverbal-tmp-" not in n and not n.endswith("@") for n in saved), saved
    assert not set(saved) & set(gated), saved  # the shots being baked when it was cancelled were not saved
    assert set(saved) <= {n + ".blend" for n in names[:4]}, saved
    if saved:  # what was saved before the cancel is whole
        keyed = fs.wrists([str(out / n) for n in saved], env)
        assert all(w["action"] and w["motion"] > 1e-3 for w in keyed.values()), keyed
    log_text = open(log, errors="replace").read()
    assert "interrupted" in log_text, log_text[-3000:]
    assert fs.processes_in(cluster["root"] / "env_cancel", "blender") == []
