#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Farm side of `coverbal bake` (docs/farm.md): submit a bake as a Slurm job array, run one farm task, and merge
the per-task reports into one report of the same format (docs/batch.md, "Report").

  coverbal_farm.py slurm SHOT.blend ... (--output-dir DIR | --in-place) --work-dir DIR [bake options]
                   [--shots-per-task K] [--cpus-per-task N] [--max-parallel M] [--partition P] [--time T]
                   [--sbatch-arg ARG ...] [--coverbal PATH] [--python PATH] [--report MERGED.json] [--wait]
  coverbal_farm.py merge -o MERGED.json (--manifest MANIFEST.json | --part REPORT SHOT [SHOT ...] ...)
                   [--exit-zero]
  coverbal_farm.py task --report REPORT.json -- COMMAND [ARG ...]
  coverbal_farm.py verdict MERGED.json

`slurm` writes the task lists, the two batch scripts and a manifest into --work-dir, submits an array (one task
per K shots, each running `coverbal bake --jobs N` with its own report) and a gather job that depends on the
whole array (afterany: it runs when tasks failed too) and merges the reports; --wait blocks until the gather job
ends and exits with its status.

`merge` gives every expected shot exactly one entry: the one from its task's report, or a `failed` entry naming
the task and its log when that report is missing or unreadable (a task killed, timed out or cancelled writes
none). Exit 0 when every shot is ok or skipped, 1 when any failed (0 with --exit-zero, for a farm whose verdict
tasks carry the job's state), 2 for usage errors. The merged report is readable like any other output file
(mode 0666 less the umask), not only by the account that wrote it.

`task` runs a `coverbal bake` command for Flamenco, whose Manager runs a task only when every task it depends on
*completed* and retries a failed task on other Workers: after making the folder of its --report it runs the
command and exits 0 whenever the bake ran its course, whether shots failed (recorded in the report) or the bake
died without a complete report (a crash: the merge names its shots failed, pointing at the task's log), so the merge
task always runs. It keeps a non-zero status only where a retry on another Worker can help: the report's folder
cannot be made, the command cannot be started, or the task was interrupted (the Worker stopping or the job cancelled).

`verdict` exits 1 when the merged report says a shot failed (or cannot be read), else 0: the Flamenco job ends
with enough verdict tasks that their failure fails the job under the Manager's 10 % rule (docs/farm.md).

Standard library only (Python 3.8+), so it runs on any farm node that has a python3.
"""
import argparse
import datetime
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile

REPORT_FORMAT = "coverbal-bake-report"
REPORT_VERSIONS = (1,)           # the versions of docs/batch.md this merge reads and writes
MANIFEST_FORMAT = "coverbal-farm-manifest"
MANIFEST_VERSION = 1
FILE_STATUSES = ("ok", "failed", "skipped")
BAKE_VALUE_OPTIONS = ("--link", "--model", "--seed", "--blender", "--timeout")
# Exit statuses of an interrupted bake (SIGINT, SIGTERM: 128 + n from a shell or coverbal bake, -n from Python's
# subprocess): the Worker is stopping or the job was cancelled, so the task must not count as done.
INTERRUPTED = (130, 143, -2, -15)


class FarmError(Exception):
    """A usage or input problem, reported in one line (exit 2)."""


# ---------------------------------------------------------------------------------------------------------------
# Reports

def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_json_atomic(path, data):
    """Writes data as JSON to path through a temporary file in the same folder and a rename. The file gets the
    mode any new file would (0666 less the umask), not mkstemp's private 0600."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp", dir=folder)
    try:
        if hasattr(os, "fchmod"):
            os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=2)
            fh.write("\n")
        os.replace(tmp, path)
    except BaseException:
        try:
            os.remove(tmp)
        except OSError:
            pass
        raise


def read_report(path):
    """The report at path; raises ValueError naming the file and the problem."""
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except FileNotFoundError:
        raise ValueError("%s: no such report" % path)
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError("%s: cannot read the report: %s" % (path, e))
    except json.JSONDecodeError as e:
        raise ValueError("%s: not a JSON report (truncated or corrupt?): %s" % (path, e))
    if not isinstance(data, dict) or data.get("format") != REPORT_FORMAT:
        raise ValueError("%s: not a %s" % (path, REPORT_FORMAT))
    if data.get("version") not in REPORT_VERSIONS:
        raise ValueError("%s: report version %r, this merge reads %s"
                         % (path, data.get("version"), ", ".join(map(str, REPORT_VERSIONS))))
    files = data.get("files")
    if not isinstance(files, list) or not all(isinstance(f, dict) and isinstance(f.get("file"), str)
                                              and f.get("status") in FILE_STATUSES for f in files):
        raise ValueError("%s: its 'files' are not a list of file entries" % path)
    return data


def failed_entry(shot, error):
    return {"type": "file", "file": shot, "status": "failed", "output": None, "error": error, "warnings": [],
            "seconds": 0.0, "links": []}


def _parse_time(text):
    try:
        return datetime.datetime.strptime(text, "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=datetime.timezone.utc)
    except (TypeError, ValueError):
        return None


def _utc(t):
    return t.strftime("%Y-%m-%dT%H:%M:%SZ")


def merge_reports(parts):
    """One report from the parts of a farm job.

    parts: [{"report": path, "files": [shot, ...], "task": name, "log": path or None}] in the job's order. The
    merged report has one entry per expected shot, in that order, and a "parts" list saying what each part's
    report was ("ok", "missing", "invalid")."""
    merged_files, part_info, reports = [], [], []
    for part in parts:
        task = part.get("task") or os.path.basename(part["report"])
        where = " (log: %s)" % part["log"] if part.get("log") else ""
        try:
            report = read_report(part["report"])
            problem = None
        except ValueError as e:
            report, problem = None, str(e)
        info = {"task": task, "report": part["report"], "files": list(part["files"]), "log": part.get("log")}
        if report is None:
            missing = not os.path.exists(part["report"])
            info.update(status="missing" if missing else "invalid", error=problem)
            why = ("wrote no report (killed, timed out, cancelled or crashed)" if missing
                   else "left a report that cannot be read: %s" % problem)
            merged_files += [failed_entry(shot, "%s: farm task %s %s%s" % (shot, task, why, where))
                             for shot in part["files"]]
        else:
            reports.append(report)
            by_file = {}
            for entry in report["files"]:
                by_file.setdefault(os.path.abspath(entry["file"]), entry)
            unknown = sorted(set(by_file) - {os.path.abspath(s) for s in part["files"]})
            info.update(status="ok", error=None)
            if unknown:
                info["error"] = "entries for files the task was not given: %s" % ", ".join(unknown)
            for shot in part["files"]:
                entry = by_file.get(os.path.abspath(shot))
                merged_files.append(entry if entry is not None else failed_entry(
                    shot, "%s: farm task %s finished without an entry for it in %s%s"
                    % (shot, task, part["report"], where)))
        part_info.append(info)

    first = reports[0] if reports else {}
    starts = [t for t in (_parse_time(r.get("started")) for r in reports) if t]
    ends = [_parse_time(r.get("started")) + datetime.timedelta(seconds=float(r.get("seconds") or 0))
            for r in reports if _parse_time(r.get("started"))]
    now = datetime.datetime.now(datetime.timezone.utc)
    started = min(starts) if starts else now
    summary = {"files": len(merged_files), "links": sum(len(f.get("links") or []) for f in merged_files)}
    for status in FILE_STATUSES:
        summary[status] = sum(1 for f in merged_files if f["status"] == status)
    warnings = []
    for key in ("mode", "output_dir", "options", "coverbal"):
        values = {json.dumps(r.get(key), sort_keys=True) for r in reports}
        if len(values) > 1:
            warnings.append("the parts' reports differ in %r: %s" % (key, ", ".join(sorted(values))))
    return {
        "format": REPORT_FORMAT,
        "version": REPORT_VERSIONS[-1],
        "coverbal": first.get("coverbal", "unknown"),
        "blender": first.get("blender", {"path": "", "version": None}),
        "started": _utc(started),
        "seconds": round(max(0.0, ((max(ends) if ends else now) - started).total_seconds()), 3),
        "jobs": sum(int(r.get("jobs") or 1) for r in reports) or 1,
        "mode": first.get("mode", "output-dir"),
        "output_dir": first.get("output_dir"),
        "options": first.get("options", {"links": [], "model": None, "seed": None, "force": False}),
        "summary": summary,
        "files": merged_files,
        "parts": part_info,
        "warnings": warnings,
    }


def read_manifest(path):
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, ValueError) as e:
        raise FarmError("%s: cannot read the manifest: %s" % (path, e))
    if not isinstance(data, dict) or data.get("format") != MANIFEST_FORMAT or data.get("version") != MANIFEST_VERSION:
        raise FarmError("%s: not a %s version %d" % (path, MANIFEST_FORMAT, MANIFEST_VERSION))
    return data


def cmd_merge(args):
    if args.manifest and args.part:
        raise FarmError("merge: give --manifest or --part, not both")
    if args.manifest:
        parts = read_manifest(args.manifest)["parts"]
    elif args.part:
        parts = [{"report": p[0], "files": p[1:], "task": "%d" % i} for i, p in enumerate(args.part)]
        for p in parts:
            if not p["files"]:
                raise FarmError("merge: --part %s names no shot" % p["report"])
    else:
        raise FarmError("merge: give --manifest or --part REPORT SHOT ...")
    merged = merge_reports(parts)
    write_json_atomic(args.output, merged)
    s = merged["summary"]
    print("merged %d report(s) into %s: baked %d, skipped %d, failed %d of %d files"
          % (len(parts), args.output, s["ok"], s["skipped"], s["failed"], s["files"]))
    for f in merged["files"]:
        if f["status"] == "failed":
            print("failed: %s" % f["error"], file=sys.stderr)
    return 1 if s["failed"] and not args.exit_zero else 0


def cmd_verdict(args):
    try:
        report = read_report(args.report)
    except ValueError as e:
        print("coverbal_farm verdict: %s" % e, file=sys.stderr)
        return 1
    failed = [f["file"] for f in report["files"] if f["status"] == "failed"]
    if failed:
        print("coverbal_farm verdict: %d of %d shots failed (see %s): %s"
              % (len(failed), len(report["files"]), args.report, ", ".join(failed)), file=sys.stderr)
        return 1
    print("coverbal_farm verdict: all %d shots baked or up to date (%s)" % (len(report["files"]), args.report))
    return 0


# ---------------------------------------------------------------------------------------------------------------
# One farm task (Flamenco)

def cmd_task(args):
    command = args.argv[1:] if args.argv[:1] == ["--"] else args.argv
    if not command:
        raise FarmError("task: no command after --")
    try:
        os.makedirs(os.path.dirname(os.path.abspath(args.report)), exist_ok=True)
    except OSError as e:
        raise FarmError("task: cannot make the report's folder: %s" % e)
    try:
        rc = subprocess.call(command)
    except OSError as e:
        print("coverbal_farm task: cannot run %s: %s" % (command[0], e), file=sys.stderr)
        return 127
    if rc == 0:
        return 0
    if rc in INTERRUPTED:
        print("coverbal_farm task: the bake was interrupted (status %d): left for the farm to run again" % rc,
              file=sys.stderr)
        return rc
    try:
        report = read_report(args.report)
    except ValueError as e:
        print("coverbal_farm task: the bake ended with status %d and left no usable report (%s): the merge task "
              "reports this task's shots failed" % (rc, e), file=sys.stderr)
        return 0
    failed = [f["file"] for f in report["files"] if f["status"] == "failed"]
    if not failed:
        # The bake says it failed, its report names no failed shot: that report cannot be trusted, so every shot of
        # it is recorded failed (a re-run skips what is in fact up to date).
        why = "coverbal bake exited with status %d although its report names no failed shot (see the task's log)" % rc
        for entry in report["files"]:
            entry.update(status="failed", error="%s: %s" % (entry["file"], why))
        report.setdefault("summary", {}).update(ok=0, skipped=0, failed=len(report["files"]))
        try:
            write_json_atomic(args.report, report)
        except OSError as e:
            print("coverbal_farm task: cannot rewrite %s: %s" % (args.report, e), file=sys.stderr)
            return 1
        failed = [f["file"] for f in report["files"]]
    print("coverbal_farm task: %d of %d shots failed (recorded in %s; the merge task reports them): %s"
          % (len(failed), len(report["files"]), args.report, ", ".join(failed)))
    return 0


# ---------------------------------------------------------------------------------------------------------------
# Slurm

def bake_options(args):
    """The `coverbal bake` options every task gets (paths absolute: tasks run in the work folder)."""
    out = ["--in-place"] if args.in_place else ["--output-dir", os.path.abspath(args.output_dir)]
    for link in args.link or []:
        out += ["--link", link]
    if args.model:
        out += ["--model", os.path.abspath(args.model)]
    if args.seed is not None:
        out += ["--seed", str(args.seed)]
    if args.blender:
        out += ["--blender", os.path.abspath(args.blender) if os.sep in args.blender else args.blender]
    if args.timeout is not None:
        out += ["--timeout", str(args.timeout)]
    if args.force:
        out.append("--force")
    return out


def resolve_program(name, what):
    if os.sep in name:
        path = os.path.abspath(name)
        if not os.access(path, os.X_OK):
            raise FarmError("%s %s is not an executable file" % (what, path))
        return path
    found = shutil.which(name)
    if not found:
        raise FarmError("%s: no %r on PATH (pass its path)" % (what, name))
    return found


def chunks(items, size):
    return [items[i:i + size] for i in range(0, len(items), size)]


ARRAY_SCRIPT = """#!/bin/bash
# coverbal bake as a Slurm array task (written by coverbal_farm.py slurm; SPDX-License-Identifier: GPL-3.0-or-later)
set -u
task=$(printf '%04d' "${{SLURM_ARRAY_TASK_ID:?not a Slurm array task}}")
mapfile -t shots < {tasks}/"$task".txt
jobs=${{SLURM_CPUS_PER_TASK:-1}}
(( jobs > ${{#shots[@]}} )) && jobs=${{#shots[@]}}
exec {coverbal} bake "${{shots[@]}}" {options} --jobs "$jobs" --report {reports}/"$task".json --progress text
"""

GATHER_SCRIPT = """#!/bin/bash
# Merges the array's reports (written by coverbal_farm.py slurm; SPDX-License-Identifier: GPL-3.0-or-later)
exec {python} {tool} merge --manifest {manifest} -o {report}
"""


def cmd_slurm(args):
    if bool(args.output_dir) == bool(args.in_place):
        raise FarmError("slurm: give exactly one of --output-dir DIR and --in-place")
    if args.shots_per_task < 1 or args.cpus_per_task < 1:
        raise FarmError("slurm: --shots-per-task and --cpus-per-task must be at least 1")
    shots = [os.path.abspath(s) for s in args.shots]
    if len(set(shots)) != len(shots):
        raise FarmError("slurm: a shot is given twice")
    for shot in shots:
        if "\n" in shot:
            raise FarmError("slurm: a shot path holds a line break: %r" % shot)
    coverbal = resolve_program(args.coverbal, "--coverbal")
    python = resolve_program(args.python, "--python")
    sbatch = resolve_program("sbatch", "sbatch (Slurm's client)")
    work = os.path.abspath(args.work_dir)
    tasks_dir, reports_dir, logs_dir = (os.path.join(work, d) for d in ("tasks", "reports", "logs"))
    for d in (tasks_dir, reports_dir, logs_dir):
        os.makedirs(d, exist_ok=True)
    stale = [f for f in os.listdir(reports_dir) if f.endswith(".json")]
    if stale:
        raise FarmError("slurm: %s already holds reports of an earlier submission: use a new --work-dir"
                        % reports_dir)
    report = os.path.abspath(args.report or os.path.join(work, "report.json"))

    parts = []
    for i, group in enumerate(chunks(shots, args.shots_per_task)):
        name = "%04d" % i
        with open(os.path.join(tasks_dir, name + ".txt"), "w", encoding="utf-8") as fh:
            fh.write("".join(s + "\n" for s in group))
        parts.append({"task": name, "files": group, "report": os.path.join(reports_dir, name + ".json"),
                      "log": None})
    q = shlex.quote
    array_script = os.path.join(work, "bake.sbatch")
    with open(array_script, "w", encoding="utf-8") as fh:
        fh.write(ARRAY_SCRIPT.format(tasks=q(tasks_dir), reports=q(reports_dir), coverbal=q(coverbal),
                                     options=" ".join(q(o) for o in bake_options(args))))
    manifest = os.path.join(work, "manifest.json")
    gather_script = os.path.join(work, "gather.sbatch")
    with open(gather_script, "w", encoding="utf-8") as fh:
        fh.write(GATHER_SCRIPT.format(python=q(python), tool=q(os.path.abspath(__file__)), manifest=q(manifest),
                                      report=q(report)))
    for script in (array_script, gather_script):
        os.chmod(script, 0o755)

    common = ["--parsable", "--chdir", work] + list(args.sbatch_arg or [])
    if args.partition:
        common += ["--partition", args.partition]
    array = "0-%d" % (len(parts) - 1) + ("%%%d" % args.max_parallel if args.max_parallel else "")
    array_cmd = [sbatch] + common + ["--job-name", args.job_name, "--array", array,
                                     "--cpus-per-task", str(args.cpus_per_task),
                                     "--output", os.path.join(logs_dir, "bake_%A_%a.log")]
    if args.time:
        array_cmd += ["--time", args.time]
    array_id = submit(array_cmd + [array_script])
    for part in parts:
        part["log"] = os.path.join(logs_dir, "bake_%s_%d.log" % (array_id, int(part["task"])))
    write_json_atomic(manifest, {"format": MANIFEST_FORMAT, "version": MANIFEST_VERSION, "engine": "slurm",
                                 "array_job": array_id, "report": report, "parts": parts})
    gather_cmd = [sbatch] + common + ["--job-name", args.job_name + "-gather", "--cpus-per-task", "1",
                                      "--dependency", "afterany:%s" % array_id, "--kill-on-invalid-dep=no",
                                      "--output", os.path.join(logs_dir, "gather_%j.log")]
    if args.wait:
        gather_cmd.append("--wait")
    print("submitted array job %s (%d task(s) of at most %d shot(s), %d CPU(s) each); the gather job writes %s"
          % (array_id, len(parts), args.shots_per_task, args.cpus_per_task, report), flush=True)
    if not args.wait:
        gather_id = submit(gather_cmd + [gather_script])
        print("submitted gather job %s (after the whole array)" % gather_id)
        return 0
    proc = subprocess.run(gather_cmd + [gather_script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          universal_newlines=True)
    gather_id = proc.stdout.strip().split(";")[0] if proc.stdout.strip() else "?"
    if not os.path.exists(report):
        raise FarmError("slurm: gather job %s ended (sbatch exit %d) without writing %s: %s"
                        % (gather_id, proc.returncode, report, proc.stderr.strip()))
    summary = read_report(report)["summary"]
    print("gather job %s: baked %d, skipped %d, failed %d of %d files (%s)"
          % (gather_id, summary["ok"], summary["skipped"], summary["failed"], summary["files"], report))
    return 1 if summary["failed"] else 0


def submit(cmd):
    """Runs sbatch --parsable; returns the job id."""
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, universal_newlines=True)
    if proc.returncode != 0:
        raise FarmError("sbatch failed (exit %d): %s" % (proc.returncode, proc.stderr.strip() or proc.stdout))
    return proc.stdout.strip().split(";")[0]


# ---------------------------------------------------------------------------------------------------------------

def parser():
    p = argparse.ArgumentParser(prog="coverbal_farm.py", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="verb", required=True)

    m = sub.add_parser("merge", help="merge per-task reports into one")
    m.add_argument("-o", "--output", required=True, help="the merged report (written atomically)")
    m.add_argument("--manifest", help="a manifest written by `slurm` (its parts: report, shots, log)")
    m.add_argument("--part", nargs="+", action="append", metavar=("REPORT", "SHOT"),
                   help="a task's report and the shots it was given (repeatable)")
    m.add_argument("--exit-zero", action="store_true",
                   help="exit 0 when shots failed too (the report says so; verdict tasks give the job its state)")

    v = sub.add_parser("verdict", help="exit 1 if the merged report names a failed shot")
    v.add_argument("report", help="the merged report")

    t = sub.add_parser("task", help="run one `coverbal bake` farm task (makes the report's folder; a bake that ran "
                                    "its course exits 0, failed shots or not)")
    t.add_argument("--report", required=True, help="the report the command writes")
    t.add_argument("argv", nargs=argparse.REMAINDER, metavar="-- COMMAND ARG", help="the bake command")

    s = sub.add_parser("slurm", help="submit a bake as a Slurm job array with a gather job")
    s.add_argument("shots", nargs="+", metavar="SHOT.blend")
    where = s.add_mutually_exclusive_group()
    where.add_argument("--output-dir")
    where.add_argument("--in-place", action="store_true")
    s.add_argument("--link", action="append", metavar="ARMATURE[:STRIP]")
    s.add_argument("--model")
    s.add_argument("--seed", type=int)
    s.add_argument("--blender", help="the Blender on the nodes (default: coverbal bake's default)")
    s.add_argument("--timeout", type=float, help="coverbal bake --timeout")
    s.add_argument("--force", action="store_true")
    s.add_argument("--work-dir", required=True, help="shared folder for task lists, scripts, reports, logs")
    s.add_argument("--report", help="merged report (default WORK_DIR/report.json)")
    s.add_argument("--shots-per-task", type=int, default=1, help="shots per array task (default 1)")
    s.add_argument("--cpus-per-task", type=int, default=1,
                   help="CPUs per task; coverbal bake --jobs is min(this, shots in the task) (default 1)")
    s.add_argument("--max-parallel", type=int, help="at most this many array tasks at once (%%M)")
    s.add_argument("--partition")
    s.add_argument("--time", help="time limit per array task (sbatch --time)")
    s.add_argument("--job-name", default="coverbal-bake")
    s.add_argument("--sbatch-arg", action="append", help="extra sbatch option, e.g. --sbatch-arg=--mem=4G")
    s.add_argument("--coverbal", default="coverbal", help="the coverbal binary (default: coverbal on PATH)")
    s.add_argument("--python", default="python3", help="python for the gather job (default python3)")
    s.add_argument("--wait", action="store_true", help="wait for the gather job; exit 1 if any shot failed")
    return p


def main(argv=None):
    args = parser().parse_args(argv)
    try:
        return {"merge": cmd_merge, "task": cmd_task, "slurm": cmd_slurm, "verdict": cmd_verdict}[args.verb](args)
    except FarmError as e:
        print("coverbal_farm.py: %s" % e, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
