# SPDX-License-Identifier: GPL-3.0-or-later
"""scripts/farm/coverbal_farm.py merge and task on reports written here (no Blender): every expected shot gets
one entry, a task that left no report or a broken one is reported as failed naming the task and its log, the
merged report keeps the report format of docs/batch.md, and the Flamenco task wrapper keeps the failures of
usage errors, interrupts and missing reports."""
import json
import os
import subprocess
import sys

import pytest

import farm_support as fs

sys.path.insert(0, fs.FARM)
import coverbal_farm  # noqa: E402

REQUIRED_TOP = ("format", "version", "coverbal", "blender", "started", "seconds", "jobs", "mode", "output_dir",
                "options", "summary", "files")


def file_entry(path, status="ok", links=1, error=None):
    return {"type": "file", "file": path, "status": status, "output": None if status == "failed" else path + ".out",
            "error": error if status == "failed" else None, "warnings": [], "seconds": 1.5,
            "links": [{"type": "link", "file": path, "scene": "Scene", "armature": "Ada", "strip": "Interview",
                       "status": status, "error": None, "warnings": [], "frames": [1, 10], "frame_count": 10,
                       "gesture_share": 0.5, "action": "Ada: Interview", "seed": 0, "model": None,
                       "seconds": 1.0}] * links}


def report(entries, started="2026-12-20T10:00:00Z", seconds=10.0, jobs=1):
    return {"format": "coverbal-bake-report", "version": 1, "coverbal": "0.1.0",
            "blender": {"path": "/usr/bin/blender", "version": "3.4.1"}, "started": started, "seconds": seconds,
            "jobs": jobs, "mode": "output-dir", "output_dir": "/out",
            "options": {"links": [], "model": None, "seed": None, "force": False},
            "summary": {"files": len(entries), "ok": sum(e["status"] == "ok" for e in entries),
                        "failed": sum(e["status"] == "failed" for e in entries),
                        "skipped": sum(e["status"] == "skipped" for e in entries),
                        "links": sum(len(e["links"]) for e in entries)},
            "files": entries}


def write(path, data):
    with open(path, "w") as fh:
        fh.write(data if isinstance(data, str) else json.dumps(data))
    return str(path)


def merge(tmp_path, *parts):
    out = tmp_path / "merged.json"
    argv = ["merge", "-o", str(out)]
    for p in parts:
        argv += ["--part"] + list(p)
    rc = coverbal_farm.main(argv)
    return rc, (json.loads(out.read_text()) if out.exists() else None)


def test_two_complete_parts_merge_in_job_order(tmp_path):
    a, b, c = "/s/a.blend", "/s/b.blend", "/s/c.blend"
    r1 = write(tmp_path / "t1.json", report([file_entry(b), file_entry(a, links=2)],
                                            started="2026-12-20T10:00:00Z", seconds=30))
    r2 = write(tmp_path / "t2.json", report([file_entry(c, "skipped")], started="2026-12-20T10:00:20Z", seconds=40))
    rc, merged = merge(tmp_path, [r1, a, b], [r2, c])
    assert rc == 0
    assert [f["file"] for f in merged["files"]] == [a, b, c]
    assert merged["summary"] == {"files": 3, "ok": 2, "failed": 0, "skipped": 1, "links": 4}
    for key in REQUIRED_TOP:
        assert key in merged
    assert merged["format"] == "coverbal-bake-report" and merged["version"] == 1
    assert merged["started"] == "2026-12-20T10:00:00Z"
    assert merged["seconds"] == 60.0  # first start to last end
    assert [p["status"] for p in merged["parts"]] == ["ok", "ok"]
    assert coverbal_farm.read_report(str(tmp_path / "merged.json"))  # readable as a report again


def test_missing_and_broken_reports_fail_their_shots_by_name(tmp_path):
    a, b, c, d = "/s/a.blend", "/s/b.blend", "/s/c.blend", "/s/d.blend"
    good = write(tmp_path / "t1.json", report([file_entry(a)]))
    truncated = write(tmp_path / "t2.json", json.dumps(report([file_entry(b)]))[:80])
    other = write(tmp_path / "t4.json", dict(report([file_entry(d)]), version=99))
    rc, merged = merge(tmp_path, [good, a], [truncated, b], [str(tmp_path / "never.json"), c], [other, d])
    assert rc == 1
    status = {f["file"]: f for f in merged["files"]}
    assert status[a]["status"] == "ok"
    assert status[b]["status"] == "failed" and "cannot be read" in status[b]["error"] and b in status[b]["error"]
    assert "truncated or corrupt" in status[b]["error"]
    assert status[c]["status"] == "failed" and "wrote no report" in status[c]["error"]
    assert status[c]["error"].startswith(c + ": farm task 2 ")
    assert "version 99" in status[d]["error"]
    assert [p["status"] for p in merged["parts"]] == ["ok", "invalid", "missing", "invalid"]
    assert merged["summary"]["failed"] == 3 and merged["summary"]["files"] == 4


def test_a_report_without_an_entry_for_a_shot_fails_that_shot(tmp_path):
    a, b = "/s/a.blend", "/s/b.blend"
    r = write(tmp_path / "t.json", report([file_entry(a), file_entry("/s/stranger.blend")]))
    rc, merged = merge(tmp_path, [r, a, b])
    assert rc == 1
    assert [f["status"] for f in merged["files"]] == ["ok", "failed"]
    assert "without an entry" in merged["files"][1]["error"]
    assert "stranger.blend" in merged["parts"][0]["error"]


def test_manifest_names_the_logs(tmp_path):
    a = "/s/a.blend"
    manifest = write(tmp_path / "m.json", {"format": "coverbal-farm-manifest", "version": 1, "parts": [
        {"task": "0000", "files": [a], "report": str(tmp_path / "none.json"), "log": "/logs/bake_7_0.log"}]})
    out = tmp_path / "merged.json"
    assert coverbal_farm.main(["merge", "--manifest", manifest, "-o", str(out)]) == 1
    assert "(log: /logs/bake_7_0.log)" in json.loads(out.read_text())["files"][0]["error"]
    bad = write(tmp_path / "bad.json", {"format": "something else"})
    assert coverbal_farm.main(["merge", "--manifest", bad, "-o", str(out)]) == 2


def test_usage_errors_exit_2(tmp_path, capsys):
    out = str(tmp_path / "m.json")
    assert coverbal_farm.main(["merge", "-o", out]) == 2
    assert coverbal_farm.main(["merge", "-o", out, "--part", str(tmp_path / "r.json")]) == 2
    assert "names no shot" in capsys.readouterr().err
    assert not os.path.exists(out)


def run_task(tmp_path, exit_code, write_report, statuses=("ok", "failed")):
    """`task` around a command that writes (or not) a report and exits with exit_code."""
    rep = tmp_path / "task.json"
    body = report([file_entry("/s/%d.blend" % i, s) for i, s in enumerate(statuses)])
    script = ("import json,os,sys\n" + ("json.dump(%r, open(%r, 'w'))\n" % (body, str(rep)) if write_report else "")
              + ("os.kill(os.getpid(), %d)\n" % -exit_code if exit_code < 0 else "sys.exit(%d)\n" % exit_code))
    return subprocess.call([sys.executable, fs.FARM_TOOL, "task", "--report", str(rep), "--",
                            sys.executable, "-c", script])


# A task completes whenever the bake ran its course, so that the merge (which Flamenco runs only after every bake
# task completed) always runs and names the failed shots; only an interrupt keeps its status, for a re-run.
@pytest.mark.parametrize("exit_code,write_report,statuses,expected,recorded", [
    (0, True, ("ok", "ok"), 0, ("ok", "ok")),
    (1, True, ("ok", "failed"), 0, ("ok", "failed")),  # some shots failed, the report has them: the merge reports them
    (1, True, ("failed",), 0, ("failed",)),
    (1, False, (), 0, None),                 # died without a report: the merge names the task's shots failed
    (-11, False, (), 0, None),               # crashed (SIGSEGV)
    (1, True, ("ok",), 0, ("failed",)),      # exit 1, nothing failed in the report: not explained, all recorded failed
    (2, True, ("ok", "skipped"), 0, ("failed", "failed")),  # usage error with a stale report
    (130, False, (), 130, None),             # interrupted: left for the farm to run again
    (143, False, (), 143, None),
])
def test_task_wrapper(tmp_path, exit_code, write_report, statuses, expected, recorded):
    assert run_task(tmp_path, exit_code, write_report, statuses) == expected
    if recorded is None:
        assert not (tmp_path / "task.json").exists()
    else:
        rep = json.loads((tmp_path / "task.json").read_text())
        assert tuple(f["status"] for f in rep["files"]) == recorded
        if recorded != statuses:
            assert all("although its report names no failed shot" in f["error"] for f in rep["files"])


def test_task_wrapper_without_the_program(tmp_path):
    rc = subprocess.call([sys.executable, fs.FARM_TOOL, "task", "--report", str(tmp_path / "r.json"), "--",
                          str(tmp_path / "no-such-program")])
    assert rc == 127
