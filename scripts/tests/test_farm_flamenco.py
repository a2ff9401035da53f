# SPDX-License-Identifier: GPL-3.0-or-later
"""The Flamenco job type scripts/farm/coverbal_bake.js, compiled under Node by a stand-in of Flamenco 3's job
compiler (flamenco_standin.js: the documented `author`, `path` and `job` API with the Manager's semantics), and
the commands it emits run for real by a stand-in Manager and Worker with the Manager's rules (dependencies must
complete, failed tasks retried on up to 3 Workers, a job fails at 10 % failed tasks; farm_support) on shots made
here with the add-on's Link operator: the good shots are baked into the output folder with their sources unchanged,
the broken one is reported failed by name in the merged report, and the job fails by its verdict tasks. A stub
bake shows the same for a crashed shot among twelve tasks, where one failed task is under the 10 % rule."""
import json
import math
import os
import sys

import pytest

import farm_support as fs
import repo

SHOTS = ["/shared/seq010/sh%03d.blend" % i for i in range(10, 60, 10)]  # five shots, paths as a TD gives them


def job(tmp, **settings):
    base = {"shots": ";".join(SHOTS), "output_dir": "/shared/seq010/baked", "report_root": "/shared/reports"}
    base.update(settings)
    return {"name": "Seq 010: bake", "type": "coverbal-bake", "priority": 50, "submitter_platform": "linux",
            "created": "2026-12-20T10:11:12Z", "settings": base}


@pytest.fixture(scope="module")
def tmp_module(tmp_path_factory):
    try:
        fs.node()
    except fs.Unavailable as e:
        pytest.skip(str(e))
    return tmp_path_factory.mktemp("flamenco")


def bake_argv(task):
    """The coverbal bake command inside a bake task's `coverbal_farm.py task -- ...` exec command."""
    (cmd,) = task["commands"]
    assert cmd["name"] == "exec" and cmd["parameters"]["exe"] == "{coverbalfarm}"
    args = cmd["parameters"]["args"]
    assert args[:2] == ["task", "--report"] and args[3] == "--"
    return args[2], args[4:]


def test_job_type_is_a_valid_flamenco_job_type(tmp_module):
    jt = fs.flamenco_job_type()
    assert jt["name"] == "coverbal-bake" and jt["label"] == "Coverbal Bake"
    settings = {s["key"]: s for s in jt["settings"]}
    assert settings["shots"]["required"] and settings["report_root"]["required"]
    assert settings["shots"]["evalInfo"]["showLinkButton"]
    hidden = {k: s["default"] for k, s in settings.items() if s.get("visible") == "hidden"}
    assert hidden == {"coverbal_exe": "{coverbal}", "farm_tool": "{coverbalfarm}", "blender_exe": "{blender}",
                      "blender_driver": "{coverbaldriver}"}


def test_shots_grouped_into_bake_tasks_and_a_merge(tmp_module):
    out = fs.flamenco_compile(job(tmp_module, shots_per_task=2, jobs=4, seed=3, links="Ada; Bob:Take 2"), tmp_module)
    tasks = out["tasks"]
    names = [t["name"] for t in tasks]
    assert names == ["bake-0001 sh010..sh020", "bake-0002 sh030..sh040", "bake-0003 sh050", "merge-reports",
                     "verdict-1"]
    merge, bakes, verdict = tasks[3], tasks[:3], tasks[4]
    assert [t["type"] for t in tasks] == ["blender", "blender", "blender", "misc", "misc"]
    report = out["job"]["settings"]["report"]
    assert report.startswith("/shared/reports/Seq_010_bake_") and report.endswith(".json")
    parts_dir = report[:-len(".json")]
    groups = [SHOTS[0:2], SHOTS[2:4], SHOTS[4:5]]
    merge_args = ["merge", "-o", report, "--exit-zero"]
    for i, (task, group) in enumerate(zip(bakes, groups)):
        assert task["dependencies"] == []
        part, argv = bake_argv(task)
        assert part == "%s/task-%04d.json" % (parts_dir, i + 1)
        assert argv == (["{coverbal}", "bake"] + group +
                        ["--output-dir", "/shared/seq010/baked", "--link", "Ada", "--link", "Bob:Take 2",
                         "--seed", "3", "--report", part, "--jobs", str(min(4, len(group))),
                         "--blender", "{blender}", "--progress", "text"])
        merge_args += ["--part", part] + group
    assert merge["dependencies"] == [t["uuid"] for t in bakes]
    assert merge["commands"][0]["parameters"] == {"exe": "{coverbalfarm}", "args": merge_args}
    assert verdict["dependencies"] == [merge["uuid"]]
    assert verdict["commands"][0]["parameters"] == {"exe": "{coverbalfarm}", "args": ["verdict", report]}
    for t in tasks:  # the Manager expands {variables} in strings and string arrays only
        for c in t["commands"]:
            assert c["name"] in fs.WORKER_COMMANDS
            for v in c["parameters"].values():
                assert isinstance(v, str) or (isinstance(v, list) and all(isinstance(x, str) for x in v))


def test_in_place_defaults_and_the_plain_blender_runner(tmp_module):
    out = fs.flamenco_compile(job(tmp_module, in_place=True, runner="blender", shots=SHOTS[0] + "\n" + SHOTS[1],
                                  output_dir=""), tmp_module)
    b1, b2, merge, _verdict = out["tasks"]
    part, argv = bake_argv(b1)
    assert argv == ["{blender}", "-b", "--factory-startup", "--python-exit-code", "1", "--python",
                    "{coverbaldriver}", "--", SHOTS[0], "--in-place", "--report", part]
    # a submission through the API may leave settings out: JOB_TYPE's defaults apply
    out = fs.flamenco_compile({"name": "x", "type": "coverbal-bake", "priority": 50, "submitter_platform": "linux",
                               "settings": {"shots": SHOTS[0], "output_dir": "/o", "report_root": "/r"}}, tmp_module)
    _, argv = bake_argv(out["tasks"][0])
    assert argv[-6:] == ["--jobs", "1", "--blender", "{blender}", "--progress", "text"]
    assert "--seed" not in argv and "--force" not in argv and "--link" not in argv


@pytest.mark.parametrize("settings,message", [
    ({"shots": " ; "}, "no shots given"),
    ({"shots": "shots/a.blend"}, "is not an absolute path"),
    ({"shots": "/s/a.blend;/s/a.blend"}, "is given twice"),
    ({"shots": "/s/notes.txt"}, "is not a .blend file"),
    ({"output_dir": ""}, "give an output folder"),
    ({"output_dir": "baked"}, "output_dir \"baked\" is not an absolute path"),
    ({"runner": "maya"}, "unknown runner"),
])
def test_bad_settings_are_refused_at_submission(tmp_module, settings, message):
    with pytest.raises(fs.CompileFailed, match=message):
        fs.flamenco_compile(job(tmp_module, **settings), tmp_module)


def test_required_setting_missing(tmp_module):
    """The Manager does not check `required` (the stand-in neither): the job type refuses the job itself."""
    submitted = job(tmp_module)
    del submitted["settings"]["report_root"]
    with pytest.raises(fs.CompileFailed, match='the setting "report_root" is required'):
        fs.flamenco_compile(submitted, tmp_module)


def test_shots_named_in_the_shots_folder_are_joined_to_it(tmp_module):
    """The shots folder is one path the Manager converts between platforms; names in it stay platform-neutral;
    absolute entries are kept as they are."""
    out = fs.flamenco_compile(job(tmp_module, shots_dir="{shared}/seq010", shots="sh010.blend; takes/sh020.blend;"
                                  "/abs/sh030.blend"), tmp_module)
    shots = [bake_argv(t)[1][2] for t in out["tasks"][:3]]
    assert shots == ["{shared}/seq010/sh010.blend", "{shared}/seq010/takes/sh020.blend", "/abs/sh030.blend"]
    out = fs.flamenco_compile(job(tmp_module, shots_dir="S:\\seq010", shots="sh010.blend"), tmp_module)
    assert bake_argv(out["tasks"][0])[1][2] == "S:/seq010/sh010.blend"
    with pytest.raises(fs.CompileFailed, match="is not an absolute path"):
        fs.flamenco_compile(job(tmp_module, shots="sh010.blend"), tmp_module)  # a name without a folder


def test_the_report_setting_has_a_default_and_flamenco_3_3_is_named():
    settings = {s["key"]: s for s in fs.flamenco_job_type()["settings"]}
    assert settings["report"]["default"] == "" and settings["report"]["editable"] is False
    with open(fs.JOB_TYPE, encoding="utf-8") as fh:
        assert "Flamenco 3.3 or newer" in fh.read()


@pytest.mark.parametrize("tasks", [1, 2, 7, 8, 9, 10, 17, 18, 40, 100, 1000])
def test_enough_verdict_tasks_that_their_failure_fails_the_job(tmp_module, tasks):
    shots = ";".join("/s/sh%04d.blend" % i for i in range(tasks))
    out = fs.flamenco_compile(job(tmp_module, shots=shots), tmp_module)
    verdicts = [t for t in out["tasks"] if t["name"].startswith("verdict-")]
    total = len(out["tasks"])
    assert total == tasks + 1 + len(verdicts)
    assert int(100 * len(verdicts) / total) >= fs.JOB_FAIL_PERCENT
    fewer = len(verdicts) - 1  # and no more of them than that takes
    assert fewer == 0 or int(100 * fewer / (total - 1)) < fs.JOB_FAIL_PERCENT


def test_variables_and_windows_drive_paths_count_as_absolute(tmp_module):
    out = fs.flamenco_compile(job(tmp_module, shots="{shared}/a.blend;S:\\seq\\b.blend", output_dir="{shared}/o"),
                              tmp_module)
    assert [t["name"] for t in out["tasks"]][0:2] == ["bake-0001 a", "bake-0002 b"]


def test_standin_keeps_the_managers_copy_semantics(tmp_module, tmp_path):
    """The stand-in must catch what the Manager would not store: a dependency added after job.addTask is lost,
    and a dependency on a task that is not in the job cannot be stored."""
    late = tmp_path / "late_dependency.js"
    late.write_text("""const JOB_TYPE = {label: "t", settings: []};
function compileJob(job) {
    const a = author.Task("a", "misc"); const b = author.Task("b", "misc");
    job.addTask(a); job.addTask(b); b.addDependency(a);
}""")
    out = fs.flamenco_compile({"name": "j", "type": "late-dependency", "settings": {}}, tmp_path, str(late))
    assert [t["dependencies"] for t in out["tasks"]] == [[], []]
    orphan = tmp_path / "orphan.js"
    orphan.write_text("""const JOB_TYPE = {label: "t", settings: []};
function compileJob(job) {
    const a = author.Task("a", "misc"); const b = author.Task("b", "misc");
    b.addDependency(a); job.addTask(b);
}""")
    with pytest.raises(fs.CompileFailed, match="not in the job"):
        fs.flamenco_compile({"name": "j", "type": "orphan", "settings": {}}, tmp_path, str(orphan))
    sloppy = tmp_path / "sloppy.js"
    sloppy.write_text("const JOB_TYPE = {label: 't', settings: []};\nfunction compileJob(job) { undeclared = 1; }")
    with pytest.raises(fs.CompileFailed, match="ReferenceError"):  # strict mode, as the Manager compiles
        fs.flamenco_compile({"name": "j", "type": "sloppy", "settings": {}}, tmp_path, str(sloppy))


# ---------------------------------------------------------------------------------------------------------------
# The emitted commands, run for real

@pytest.fixture(scope="module")
def shots(tmp_module):
    try:
        fs.blender()
    except fs.Unavailable as e:
        pytest.skip(str(e))
    folder = tmp_module / "shots"
    folder.mkdir()
    made = fs.make_shots(str(folder), ["a:3", "b:4"], str(tmp_module / "blender_env"))
    broken = folder / "broken.blend"
    broken.write_bytes(b"BLENDER-v304" + b"\0" * 200)  # a header and nothing behind it
    return made + [str(broken)]


def run_job(tmp, shots, runner, variables):
    sources = {p: fs.sha256(p) for p in shots}
    out_dir = tmp / ("baked_" + runner)
    submitted = job(tmp, shots=";".join(shots), output_dir=str(out_dir), report_root=str(tmp / ("reports_" + runner)),
                    shots_per_task=2, jobs=2, runner=runner)
    compiled = fs.flamenco_compile(submitted, str(tmp))
    env = fs.hermetic_env(str(tmp / ("worker_env_" + runner)))
    logs = tmp / ("logs_" + runner)
    logs.mkdir()
    status, job_status = fs.run_flamenco_tasks(compiled["tasks"], variables, env, str(logs))
    assert {p: fs.sha256(p) for p in shots} == sources, "a source shot was modified"
    return compiled, (status, job_status), out_dir, env


def check_result(compiled, status, out_dir, shots, env):
    a, b, broken = shots
    status, job_status = status
    logs = {name: open(log).read() if log else "" for name, (_, log) in status.items()}
    assert {n: s for n, (s, _) in status.items()} == {
        "bake-0001 a..b": "completed", "bake-0002 broken": "completed",
        "merge-reports": "completed", "verdict-1": "failed"}, logs
    assert job_status == "failed"  # 1 of 4 tasks failed: over the Manager's 10 %
    report_path = compiled["job"]["settings"]["report"]
    assert os.stat(report_path).st_mode & 0o044 == 0o044 & ~fs.umask(), "the merged report is private"
    merged = fs.read_json(report_path)
    files = {os.path.basename(f["file"]): f for f in merged["files"]}
    assert [f["file"] for f in merged["files"]] == shots
    assert files["broken.blend"]["status"] == "failed" and broken in files["broken.blend"]["error"]
    for name in ("a.blend", "b.blend"):
        entry = files[name]
        assert entry["status"] == "ok", entry
        assert entry["output"] == str(out_dir / name) and os.path.exists(entry["output"])
        (link,) = entry["links"]
        assert link["armature"] == "Ada" and link["status"] == "ok" and link["frame_count"] > 0
    assert merged["summary"]["ok"] == 2 and merged["summary"]["failed"] == 1
    keyed = fs.wrists([str(out_dir / "a.blend"), str(out_dir / "b.blend")], env)
    for name in ("a.blend", "b.blend"):
        w = keyed[str(out_dir / name)]
        assert w["action"] == files[name]["links"][0]["action"]
        assert w["curves"] > 0 and w["keys"] >= files[name]["links"][0]["frame_count"] and w["motion"] > 1e-3, w
    assert not os.path.exists(out_dir / "broken.blend")


def test_plain_blender_runner_bakes_the_shots_for_real(tmp_module, shots):
    driver = os.path.join(repo.ADDON, "coverbal", "blender", "batch.py")
    if not os.path.exists(driver):
        pytest.skip("the add-on has no batch driver (%s)" % driver)
    variables = {"blender": fs.blender(), "coverbaldriver": driver, "coverbalfarm": fs.farm_tool_command(tmp_module)}
    compiled, status, out_dir, env = run_job(tmp_module, shots, "blender", variables)
    check_result(compiled, status, out_dir, shots, env)


def test_coverbal_runner_bakes_the_shots_for_real(tmp_module, shots):
    try:
        binary = fs.coverbal()
    except fs.Unavailable as e:
        pytest.skip(str(e))
    variables = {"blender": fs.blender(), "coverbal": binary, "coverbalfarm": fs.farm_tool_command(tmp_module)}
    compiled, status, out_dir, env = run_job(tmp_module, shots, "coverbal", variables)
    check_result(compiled, status, out_dir, shots, env)
    part = fs.read_json(os.path.join(compiled["job"]["settings"]["report"][:-5], "task-0001.json"))
    assert part["jobs"] == 2  # the task's two shots baked by two Blender processes


# ---------------------------------------------------------------------------------------------------------------
# The Manager's rules with many tasks: a stub bake (fast), twelve shots one per task

STUB_BAKE = """import json, os, signal, sys
args = sys.argv[2:]
report = args[args.index("--report") + 1]
shots = [a for a in args if a.endswith(".blend")]
files = []
for shot in shots:
    name = os.path.basename(shot)
    if name.startswith("crash"):
        os.kill(os.getpid(), signal.SIGSEGV)   # dies mid-bake: no report at all
    status = "failed" if name.startswith("bad") else "ok"
    files.append({"type": "file", "file": shot, "status": status, "output": None if status == "failed" else shot,
                  "error": shot + ": cannot be read" if status == "failed" else None, "warnings": [], "seconds": 0.1,
                  "links": []})
summary = {"files": len(files), "links": 0, "ok": sum(f["status"] == "ok" for f in files),
           "failed": sum(f["status"] == "failed" for f in files), "skipped": 0}
with open(report, "w") as fh:
    json.dump({"format": "coverbal-bake-report", "version": 1, "coverbal": "stub", "started": "2026-12-24T10:00:00Z",
               "seconds": 0.1, "jobs": 1, "mode": "output-dir", "output_dir": "/o", "options": {}, "summary": summary,
               "files": files}, fh)
sys.exit(1 if summary["failed"] else 0)
"""


def stub_job(tmp, names):
    folder = tmp / ("stub_" + "_".join(n.split(".")[0] for n in names[:1]) + "_%d" % len(names))
    folder.mkdir()
    stub = folder / "coverbal"
    stub.write_text("#!%s\n%s" % (sys.executable, STUB_BAKE))
    stub.chmod(0o755)
    compiled = fs.flamenco_compile(job(tmp, shots_dir=str(folder / "shots"), shots=";".join(names),
                                       output_dir=str(folder / "baked"), report_root=str(folder / "reports")), str(tmp))
    logs = folder / "logs"
    logs.mkdir()
    variables = {"coverbal": str(stub), "blender": "/nonexistent/blender", "coverbalfarm": fs.farm_tool_command(folder)}
    status, job_status = fs.run_flamenco_tasks(compiled["tasks"], variables, dict(os.environ), str(logs))
    return compiled, status, job_status


def test_a_crashed_shot_among_twelve_tasks_still_gives_a_merged_report_and_a_failed_job(tmp_module):
    names = ["sh%02d.blend" % i for i in range(1, 12)] + ["crash07.blend"]
    compiled, status, job_status = stub_job(tmp_module, names)
    states = {n: s for n, (s, _) in status.items()}
    bakes = [n for n in states if n.startswith("bake-")]
    assert len(bakes) == 12 and all(states[n] == "completed" for n in bakes), states
    assert states["merge-reports"] == "completed"
    assert [states[n] for n in states if n.startswith("verdict-")] == ["failed", "failed"]
    assert job_status == "failed"
    merged = fs.read_json(compiled["job"]["settings"]["report"])
    by_name = {os.path.basename(f["file"]): f for f in merged["files"]}
    assert len(by_name) == 12 and by_name["crash07.blend"]["status"] == "failed"
    assert "crash07.blend" in by_name["crash07.blend"]["error"] and "wrote no report" in by_name["crash07.blend"]["error"]
    assert all(by_name[n]["status"] == "ok" for n in names if n != "crash07.blend")


def test_a_failed_shot_fails_the_job_and_a_clean_job_completes(tmp_module):
    compiled, status, job_status = stub_job(tmp_module, ["sh%02d.blend" % i for i in range(1, 15)] + ["bad.blend"])
    assert job_status == "failed" and status["merge-reports"][0] == "completed"
    compiled, status, job_status = stub_job(tmp_module, ["ok%02d.blend" % i for i in range(1, 15)])
    assert job_status == "completed", {n: s for n, (s, _) in status.items()}
    assert all(s == "completed" for s, _ in status.values())


def test_the_standin_manager_keeps_the_managers_rules(tmp_module, tmp_path):
    """What the job type is shaped for: a failed task is retried on up to three Workers, its dependants never run,
    and under 10 % failed tasks the job stays active; at 10 % it fails and the rest is cancelled."""
    def task(name, ok, deps=()):
        return {"uuid": name, "name": name, "type": "misc", "dependencies": list(deps),
                "commands": [{"name": "exec", "parameters": {"exe": "true" if ok else "false", "args": []}}]}
    tasks = [task("t%02d" % i, True) for i in range(10)] + [task("bad", False), task("after", True, ["bad"])]
    status, job_status = fs.run_flamenco_tasks(tasks, {}, dict(os.environ), str(tmp_path))
    assert status["bad"][0] == "failed" and status["after"][0] == "queued" and job_status == "active"
    assert len([f for f in os.listdir(tmp_path) if f.startswith("task-bad-")]) == 3  # three Workers tried it
    tasks = [task("t%02d" % i, True) for i in range(8)] + [task("bad", False), task("after", True, ["bad"])]
    (tmp_path / "x").mkdir()
    status, job_status = fs.run_flamenco_tasks(tasks, {}, dict(os.environ), str(tmp_path / "x"))
    assert job_status == "failed" and status["after"][0] == "canceled"
