# SPDX-License-Identifier: GPL-3.0-or-later
"""What the farm tests share: shots made in a hermetic headless Blender with the add-on's Link operator, the
`coverbal` binary of the build, a Flamenco stand-in (the job compiler under Node, flamenco_standin.js, and a
worker that runs the compiled tasks' commands for real) and a single-node Slurm cluster started and stopped
here (munged, slurmctld, slurmd with a generated slurm.conf, as the current user, in a temporary folder).

Each helper that needs something the machine lacks raises Unavailable with what is missing; the tests skip
with that message."""
import hashlib
import json
import os
import shlex
import shutil
import socket
import subprocess
import sys
import tempfile
import time

import repo

HERE = os.path.dirname(os.path.abspath(__file__))
FARM = os.path.join(repo.SCRIPTS, "farm")
JOB_TYPE = os.path.join(FARM, "coverbal_bake.js")
FARM_TOOL = os.path.join(FARM, "coverbal_farm.py")
STANDIN = os.path.join(HERE, "flamenco_standin.js")
MAKE_SCENES = os.path.join(HERE, "farm_make_scenes.py")
SPEECH = os.path.join(repo.ASSETS, "speech", "jfk.flac")
sys.path.insert(0, os.path.join(repo.ROOT, "blender_tests"))
import blender_test_support  # noqa: E402


class Unavailable(Exception):
    """Something the test needs is not on this machine (the message says what)."""


def blender():
    path = os.environ.get("BLENDER") or shutil.which("blender")
    if not path:
        raise Unavailable("no Blender (set BLENDER or put blender on PATH)")
    return path


def coverbal():
    """The `coverbal` binary of the build, if it has the bake command."""
    path = os.path.join(repo.module_dir(), "coverbal")
    if not os.access(path, os.X_OK):
        raise Unavailable("no coverbal binary at %s: build it with scripts/setup.sh" % path)
    probe = subprocess.run([path, "bake", "--help"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           universal_newlines=True, timeout=60)
    if probe.returncode != 0:
        raise Unavailable("%s has no bake command yet: %s" % (path, probe.stdout.strip()[:200]))
    return path


def hermetic_env(root):
    """The environment for every Blender (and coverbal bake) a farm test starts."""
    env = blender_test_support.hermetic_env(root)
    env["COVERBAL_MODULE_DIR"] = repo.module_dir()
    return env


def make_shots(out_dir, specs, env_root):
    """Shots OUT_DIR/NAME.blend for specs ["NAME[:SECONDS]", ...]; returns their paths."""
    env = hermetic_env(env_root)
    proc = subprocess.run([blender(), "-b", "--factory-startup", "--python-exit-code", "1", "--python",
                           MAKE_SCENES, "--", out_dir, SPEECH] + list(specs), env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, universal_newlines=True, errors="replace", timeout=600)
    paths = [os.path.join(out_dir, s.partition(":")[0] + ".blend") for s in specs]
    if proc.returncode != 0 or "Traceback" in proc.stdout or not all(map(os.path.exists, paths)):
        raise AssertionError("making shots failed (exit %d):\n%s" % (proc.returncode, proc.stdout[-4000:]))
    return paths


GATE_SCRIPT = """
# Loaded by a gated Blender (farm_support.GatedBlender) before coverbal bake's driver: the driver's file opening
# waits, for the shots named in GATED, until the test creates RELEASE; WAITING-<shot> says that it waits.
import os, sys, time
gate = os.environ["COVERBAL_TEST_GATE"]
gated = set(os.environ["COVERBAL_TEST_GATED"].split(os.pathsep))
drivers = [a for a in sys.argv if a.replace(os.sep, "/").endswith("coverbal/blender/batch.py")]
if not drivers:
    raise SystemExit("gated Blender: no coverbal/blender/batch.py driver on the command line: %r" % sys.argv)
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(drivers[0])))))
from coverbal.blender import batch
_open = batch._open
def _gated_open(path):
    name = os.path.basename(path)
    if name in gated:
        open(os.path.join(gate, "waiting-" + name), "w").close()
        while not os.path.exists(os.path.join(gate, "release")):
            time.sleep(0.02)
    return _open(path)
batch._open = _gated_open
"""


GATE_WRAPPER = """#!/bin/sh
# The real Blender with the gate script loaded just before the first --python (the driver), after the options
export COVERBAL_TEST_GATE=%(gate)s COVERBAL_TEST_GATED=%(gated)s
n=$#
inserted=0
for a do
  if [ "$a" = --python ] && [ $inserted = 0 ]; then set -- "$@" --python %(script)s; inserted=1; fi
  set -- "$@" "$a"
done
shift $n
exec %(blender)s "$@"
"""


class GatedBlender:
    """A `blender` for coverbal bake whose driver stops before opening any of the shots `gated` (base names) until
    release(): a shot that is still being baked for as long as the test wants, whatever the machine's speed.
    waiting() names the gated shots a Blender has reached. The real Blender runs (exec), with GATE_SCRIPT loaded
    before the driver; coverbal bake must use the driver of the build tree or COVERBAL_ADDON_DIR (a file path)."""

    def __init__(self, folder, gated):
        self.folder = os.path.abspath(str(folder))
        os.makedirs(self.folder, exist_ok=True)
        self.gated = list(gated)
        script = os.path.join(self.folder, "gate.py")
        with open(script, "w") as fh:
            fh.write(GATE_SCRIPT)
        self.path = os.path.join(self.folder, "blender")
        with open(self.path, "w") as fh:
            fh.write(GATE_WRAPPER % {"gate": shlex.quote(self.folder), "blender": shlex.quote(blender()),
                                     "gated": shlex.quote(os.pathsep.join(self.gated)),
                                     "script": shlex.quote(script)})
        os.chmod(self.path, 0o755)

    def waiting(self):
        return sorted(n[len("waiting-"):] for n in os.listdir(self.folder) if n.startswith("waiting-"))

    def wait_for(self, count, timeout=600, proc=None):
        """Until `count` gated shots are waiting (a state the test can see, not a guess at how long baking
        takes); the timeout only keeps a broken run from hanging."""
        deadline = time.monotonic() + timeout
        while len(self.waiting()) < count:
            if proc is not None and proc.poll() is not None:
                raise AssertionError("coverbal exited (%s) before %d gated shots were reached: %s"
                                     % (proc.returncode, count, self.waiting()))
            if time.monotonic() > deadline:
                raise AssertionError("only %s of the gated shots were reached in %d s" % (self.waiting(), timeout))
            time.sleep(0.05)

    def release(self):
        open(os.path.join(self.folder, "release"), "w").close()


def sha256(path):
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def processes_in(env_root, name=None):
    """Pids of the processes running with the hermetic folder env_root in their environment (hermetic_env), the
    ones called name only if given (/proc/PID/comm): the Blenders a test started, wherever they were started."""
    marker = ("%s=%s" % (blender_test_support.HERMETIC_ROOT_VAR, os.path.abspath(str(env_root)))).encode()
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open("/proc/%s/environ" % pid, "rb") as fh:
                if marker not in fh.read().split(b"\0"):
                    continue
            if name is not None:
                with open("/proc/%s/comm" % pid) as fh:
                    if fh.read().strip() != name:
                        continue
            found.append(int(pid))
        except OSError:
            pass
    return found


def read_json(path):
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


WRIST_CHECK = """
import bpy, json, sys
for path in sys.argv[sys.argv.index("--") + 1:]:
    bpy.ops.wm.open_mainfile(filepath=path)
    ad = bpy.data.objects["Ada"].animation_data
    action = ad.action if ad is not None else None
    hands = [fc for fc in (action.fcurves if action is not None else ()) if fc.data_path.startswith(
        ('pose.bones["LeftHand"]', 'pose.bones["RightHand"]'))]
    values = [[k.co[1] for k in fc.keyframe_points] for fc in hands]
    print("WRISTS " + json.dumps({"file": path, "action": action.name if action is not None else None,
                                  "curves": len(hands), "keys": min(map(len, values)) if values else 0,
                                  "motion": max((max(v) - min(v) for v in values if v), default=0.0)}))
"""


def wrists(paths, env):
    """{path: {"action", "curves" (wrist F-curves), "keys" (fewest keys on one), "motion" (largest value range)}}
    of the armature Ada in each .blend file, read by Blender."""
    out = subprocess.run([blender(), "-b", "--factory-startup", "--python-exit-code", "1", "--python-expr",
                          WRIST_CHECK, "--"] + list(paths), env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         universal_newlines=True, errors="replace", timeout=300)
    assert out.returncode == 0 and "Traceback" not in out.stdout, out.stdout[-3000:]
    rows = [json.loads(line[len("WRISTS "):]) for line in out.stdout.splitlines() if line.startswith("WRISTS ")]
    return {r["file"]: r for r in rows}


# ---------------------------------------------------------------------------------------------------------------
# Flamenco

def node():
    path = shutil.which("node") or shutil.which("nodejs")
    if not path:
        raise Unavailable("no Node.js (Debian package nodejs) to run the Flamenco job compiler")
    return path


def flamenco_compile(job, tmp, job_type=JOB_TYPE):
    """Compiles a submitted job (dict) with the stand-in; returns its output, or raises CompileFailed."""
    job_file = os.path.join(tmp, "submitted_job_%d.json" % time.monotonic_ns())
    with open(job_file, "w", encoding="utf-8") as fh:
        json.dump(job, fh)
    proc = subprocess.run([node(), STANDIN, job_type, job_file], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          universal_newlines=True, timeout=60)
    out = json.loads(proc.stdout)
    if proc.returncode != 0:
        raise CompileFailed(out["error"])
    return out


def flamenco_job_type(job_type=JOB_TYPE):
    proc = subprocess.run([node(), STANDIN, job_type, "--job-type"], stdout=subprocess.PIPE,
                          universal_newlines=True, timeout=60, check=True)
    return json.loads(proc.stdout)["job_type"]


class CompileFailed(Exception):
    pass


def expand(value, variables):
    """The Manager's variable replacement for a worker: {name} in strings and in arrays of strings only."""
    def one(s):
        for name, val in variables.items():
            s = s.replace("{%s}" % name, val)
        return s
    if isinstance(value, str):
        return one(value)
    if isinstance(value, list):
        return [one(v) if isinstance(v, str) else v for v in value]
    return value


def _strings(cmd, key, params, required=True):
    value = params.get(key)
    if value is None and not required:
        return []
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise AssertionError("command %s: parameter %s must be an array of strings, is %r" % (cmd, key, value))
    return value


def umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def farm_tool_command(folder):
    """An executable that runs scripts/farm/coverbal_farm.py with this test's Python, for the {coverbalfarm}
    variable (a farm whose `python3` is not the one to use points the variable at such a wrapper too)."""
    path = os.path.join(str(folder), "coverbal_farm")
    with open(path, "w") as fh:
        fh.write("#!/bin/sh\nexec %s %s \"$@\"\n" % (shlex.quote(sys.executable), shlex.quote(FARM_TOOL)))
    os.chmod(path, 0o755)
    return path


# The commands a Flamenco 3 Worker runs (its command executor's registry); a task with any other fails there.
WORKER_COMMANDS = {"echo", "sleep", "exec", "blender-render", "frames-to-video", "move-directory", "copy-file"}


# The Manager's task and job rules, as Flamenco 3's task state machine has them (internal/manager/
# task_state_machine, 3.3-3.8): a task runs only when every task it depends on is completed; a failed run
# soft-fails the task, which another Worker may take, up to task_fail_after_softfail_count (3, the default) Workers;
# then the task is failed, and the job fails when int(100 * failed / all tasks) >= 10 (its remaining tasks are
# cancelled); the job completes when every task completed; otherwise it stays active (a task that can never run
# waits forever).
SOFTFAIL_WORKERS = 3
JOB_FAIL_PERCENT = 10


def run_flamenco_tasks(tasks, variables, env, log_dir, workers=3):
    """Runs compiled tasks as a Manager with `workers` Workers would, one task at a time, by the rules above.
    Returns ({task name: (status, log path of its last run)}, job status), status one of "completed", "failed",
    "canceled", "queued" (never runnable); the job "completed", "failed" or "active"."""
    by_uuid = {t["uuid"]: t for t in tasks}
    status = {t["name"]: ("queued", None) for t in tasks}
    tries = {t["name"]: 0 for t in tasks}
    job = "active"
    while job == "active":
        ready = [t for t in tasks if status[t["name"]][0] in ("queued", "soft-failed")
                 and all(status[by_uuid[d]["name"]][0] == "completed" for d in t["dependencies"])]
        if not ready:
            break
        task = ready[0]
        tries[task["name"]] += 1
        log_path = os.path.join(log_dir, "task-%s-%d.log" % (task["uuid"], tries[task["name"]]))
        ok = _run_task(task, variables, env, log_path)
        if ok:
            status[task["name"]] = ("completed", log_path)
        elif tries[task["name"]] < min(SOFTFAIL_WORKERS, workers):
            status[task["name"]] = ("soft-failed", log_path)
        else:
            status[task["name"]] = ("failed", log_path)
            failed = sum(1 for s, _ in status.values() if s == "failed")
            if int(100 * failed / len(tasks)) >= JOB_FAIL_PERCENT:
                job = "failed"
                for name, (s, log) in status.items():
                    if s in ("queued", "soft-failed"):
                        status[name] = ("canceled", log)
    if job == "active" and all(s == "completed" for s, _ in status.values()):
        job = "completed"
    return status, job


def _run_task(task, variables, env, log_path):
    with open(log_path, "w", encoding="utf-8") as log:
        for cmd in task["commands"]:
            params = {k: expand(v, variables) for k, v in cmd["parameters"].items()}
            log.write("command %s %s\n" % (cmd["name"], json.dumps(params)))
            log.flush()
            if cmd["name"] not in WORKER_COMMANDS:
                raise AssertionError("a Flamenco 3 Worker has no command %r (it has %s)"
                                     % (cmd["name"], ", ".join(sorted(WORKER_COMMANDS))))
            if cmd["name"] == "exec":
                if not isinstance(params.get("exe"), str) or not params["exe"]:
                    raise AssertionError("exec: exe must be a non-empty string")
                argv = [params["exe"]] + _strings("exec", "args", params)
            elif cmd["name"] == "blender-render":
                argv = ([params["exe"]] + shlex.split(params.get("exeArgs", ""))
                        + _strings("blender-render", "argsBefore", params, False)
                        + ([params["blendfile"]] if params.get("blendfile") else [])
                        + _strings("blender-render", "args", params, False))
            else:
                raise AssertionError("the stand-in worker does not know command %s" % cmd["name"])
            rc = subprocess.call(argv, stdout=log, stderr=subprocess.STDOUT, env=env)
            log.write("exit status %d\n" % rc)
            if rc != 0:
                return False
    return True


# ---------------------------------------------------------------------------------------------------------------
# Slurm

def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


SLURM_CONF = """# A single-node test cluster (farm_support.SlurmCluster)
ClusterName=coverbaltest
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={ctld_port}
SlurmdPort={d_port}
AuthType=auth/munge
AuthInfo=socket={munge_socket}
CredType=cred/munge
SlurmUser={user}
SlurmdUser={user}
StateSaveLocation={root}/state
SlurmdSpoolDir={root}/spool
SlurmctldPidFile={root}/run/slurmctld.pid
SlurmdPidFile={root}/run/slurmd.pid
SlurmctldLogFile={root}/log/slurmctld.log
SlurmdLogFile={root}/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=10
MinJobAge=600
NodeName={node} NodeHostname={host} NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN
PartitionName=bake Nodes={node} Default=YES MaxTime=INFINITE State=UP
"""


class SlurmCluster:
    """A Slurm cluster of one node on this machine, run by the current user in a temporary folder.

    with SlurmCluster(root) as cluster: cluster.env is the environment for sbatch/squeue (SLURM_CONF set);
    leaving stops slurmd, slurmctld and munged (the processes started here, by their pid files)."""

    DAEMONS = ("munged", "slurmctld", "slurmd", "sbatch", "squeue", "sinfo", "scontrol")

    def __init__(self, root, cpus=None):
        self.root = os.path.abspath(root)
        self.cpus = cpus or os.cpu_count() or 1
        self.started = []  # (name, pid file)
        self.env = None

    def __enter__(self):
        missing = [d for d in self.DAEMONS if not shutil.which(d) and not os.path.exists("/usr/sbin/" + d)]
        if missing:
            raise Unavailable("Slurm/munge not installed (missing %s; Debian packages slurmctld slurmd "
                              "slurm-client munge, see scripts/apt-packages-test.txt)" % ", ".join(missing))
        try:
            self._start()
        except Unavailable:
            self.__exit__(None, None, None)
            raise
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _path(self, *parts):
        return os.path.join(self.root, *parts)

    def _daemon(self, name):
        return shutil.which(name) or "/usr/sbin/" + name

    def _start(self):
        for d in ("munge", "state", "spool", "run", "log"):
            os.makedirs(self._path(d), exist_ok=True)
        os.chmod(self.root, 0o755)
        os.makedirs(self._path("munge", "key"), mode=0o700, exist_ok=True)
        key = self._path("munge", "key", "munge.key")
        with open(key, "wb") as fh:
            fh.write(os.urandom(1024))
        os.chmod(key, 0o400)
        sock = self._path("munge", "munge.socket")
        munged = [self._daemon("munged"), "--force", "--socket=" + sock, "--key-file=" + key,
                  "--log-file=" + self._path("log", "munged.log"), "--pid-file=" + self._path("run", "munged.pid"),
                  "--seed-file=" + self._path("munge", "munged.seed")]
        self._run_daemon("munged", munged, self._path("run", "munged.pid"))
        probe = subprocess.run("munge -n -S %s | unmunge -S %s" % (shlex.quote(sock), shlex.quote(sock)),
                               shell=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               universal_newlines=True, timeout=30)
        if probe.returncode != 0:
            raise Unavailable("munge does not work here: %s" % probe.stdout.strip()[-500:])
        import pwd
        conf = self._path("slurm.conf")
        with open(conf, "w") as fh:
            fh.write(SLURM_CONF.format(host=socket.gethostname().split(".")[0], ctld_port=free_port(),
                                       d_port=free_port(), munge_socket=sock, user=pwd.getpwuid(os.getuid()).pw_name,
                                       root=self.root, node="farmnode", cpus=self.cpus))
        self.env = dict(os.environ, SLURM_CONF=conf)
        self._run_daemon("slurmctld", [self._daemon("slurmctld"), "-f", conf], self._path("run", "slurmctld.pid"))
        self._run_daemon("slurmd", [self._daemon("slurmd"), "-f", conf, "-N", "farmnode"],
                         self._path("run", "slurmd.pid"))
        deadline = time.monotonic() + 60
        state = ""
        while time.monotonic() < deadline:
            out = subprocess.run(["sinfo", "-h", "-N", "-o", "%t"], env=self.env, stdout=subprocess.PIPE,
                                 stderr=subprocess.STDOUT, universal_newlines=True, timeout=30)
            state = out.stdout.strip()
            if out.returncode == 0 and state in ("idle", "mix", "alloc"):
                return
            time.sleep(0.5)
        raise Unavailable("the test cluster's node did not come up (sinfo: %r); slurmctld log:\n%s\nslurmd log:\n%s"
                          % (state, self.log("slurmctld")[-1500:], self.log("slurmd")[-1500:]))

    def _run_daemon(self, name, argv, pid_file):
        proc = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True,
                              timeout=60, env=self.env or os.environ)
        deadline = time.monotonic() + 20
        while proc.returncode == 0 and not os.path.exists(pid_file) and time.monotonic() < deadline:
            time.sleep(0.1)
        if proc.returncode != 0 or not os.path.exists(pid_file):
            raise Unavailable("%s does not start here (exit %d): %s %s" % (name, proc.returncode, proc.stdout.strip(),
                                                                          self.log(name)[-1500:]))
        self.started.append((name, pid_file))

    def log(self, name):
        try:
            with open(self._path("log", name + ".log"), errors="replace") as fh:
                return fh.read()
        except OSError:
            return ""

    def __exit__(self, *exc):
        if self.env and any(name == "slurmctld" for name, _ in self.started):
            # Jobs still queued or running (a failed test) are cancelled first, so no task outlives the cluster.
            import pwd
            subprocess.run(["scancel", "--user", pwd.getpwuid(os.getuid()).pw_name], env=self.env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=30)
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline:
                out = subprocess.run(["squeue", "-h", "-o", "%i"], env=self.env, stdout=subprocess.PIPE,
                                     stderr=subprocess.DEVNULL, universal_newlines=True, timeout=30)
                if out.returncode != 0 or not out.stdout.strip():
                    break
                time.sleep(0.5)
        for name, pid_file in reversed(self.started):
            try:
                with open(pid_file) as fh:
                    pid = int(fh.read().strip())
            except (OSError, ValueError):
                continue
            try:
                os.kill(pid, 15)
            except ProcessLookupError:
                continue
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline:
                try:
                    os.kill(pid, 0)
                except ProcessLookupError:
                    break
                time.sleep(0.1)
            else:
                try:
                    os.kill(pid, 9)
                except ProcessLookupError:
                    pass
        self.started = []
        return False


def temp_root(prefix):
    return tempfile.mkdtemp(prefix=prefix)
