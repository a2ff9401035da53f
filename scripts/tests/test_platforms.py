# SPDX-License-Identifier: GPL-3.0-or-later
"""Windows and macOS builds, checked on this Linux machine (docs/platforms.md says what runs where):

- the core's and the CLI's GoogleTest programs for Windows, under Wine, through ctest;
- coverbal.exe generate on assets/speech/jfk.flac with the demo model, under Wine: the same labels as the Linux
  build and the same poses within 1e-4 rad;
- coverbal.exe stream under Wine, speech piped in, VMC sent over UDP to liblo's oscdump here: the same frames, bones
  and values as the Linux build's; and from a sound device (PortAudio's MME through Wine's ALSA driver), and from
  one that hears jfk.flac (Wine's PulseAudio driver, a private PulseAudio server): the speech recorded, the same
  poses as the Linux build makes of those samples;
- every Windows and macOS binary against what it may import (scripts/platforms/check_binaries.py);
- each Windows _coverbal .pyd loaded under Wine beside a stub pythonXY.dll of exactly the API its headers declare,
  Wine's "No implementation" log treated as a failure;
- the extension zips (scripts/build_extensions.py): each platform's zip holds its own wheels, one per Python,
  and nothing compiled for another platform.

The cross builds come from scripts/build_platforms.sh; COVERBAL_PLATFORMS_BUILD names the build folder holding
platforms/<platform>/build (scripts/test.sh sets it). Without it these tests are skipped, saying so.
"""
import glob
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
import zipfile

import numpy as np
import pytest

import repo

ROOT = repo.ROOT
PLATFORMS_DIR = os.path.join(repo.SCRIPTS, "platforms")
sys.path.insert(0, PLATFORMS_DIR)
import check_binaries  # noqa: E402
from build_extensions import PLATFORMS as SHIPPED  # noqa: E402  (the shared libraries shipped beside the module)

BUILD = os.environ.get("COVERBAL_PLATFORMS_BUILD")
ALL_PLATFORMS = ("windows-x64", "macos-arm64", "macos-x64")
# The platforms built for these checks: every one unless COVERBAL_TEST_PLATFORMS names fewer (scripts/test.sh leaves
# macOS x64 out for time: it is arm64's code for another processor; scripts/build_platforms.sh and this file with the
# variable unset check it).
CHECKED = tuple(p for p in os.environ.get("COVERBAL_TEST_PLATFORMS", " ".join(ALL_PLATFORMS)).split())


def require_platform(platform):
    if platform not in CHECKED:
        pytest.skip("%s is not among COVERBAL_TEST_PLATFORMS (%s): the test command leaves it out for time; "
                    "unset the variable to check it" % (platform, " ".join(CHECKED)))
PYTHONS = ["3.11", "3.13"]
pytestmark = pytest.mark.skipif(
    not BUILD or not os.path.isdir(os.path.join(BUILD or "", "platforms")),
    reason="no cross builds: set COVERBAL_PLATFORMS_BUILD to the folder scripts/build_platforms.sh built "
           "(scripts/test.sh does)")


def top():
    return os.path.join(BUILD, "platforms")


def shipped_libraries(platform):
    """The shared libraries of the platform's deps prefix that ship beside the module and the CLI."""
    return [os.path.join(top(), platform, "deps", lib) for lib in SHIPPED[platform][1]]


def platform_build(platform):
    path = os.path.join(top(), platform, "build")
    if not os.path.isdir(path):
        pytest.fail("%s was not built: scripts/build_platforms.sh --build-dir %s %s" % (platform, BUILD, platform))
    return path


def wine_run():
    return os.path.join(top(), "bin", "windows-x64-run")


def require_wine():
    if not any(shutil.which(w) for w in ("wine", "wine64")) and not os.path.exists("/usr/lib/wine/wine64"):
        pytest.fail("Wine is not installed (scripts/apt-packages-test.txt has it: apt-get install wine64)")


def wineserver():
    for w in (shutil.which("wineserver"), "/usr/lib/wine/wineserver64", "/usr/lib/wine/wineserver"):
        if w and os.path.exists(w):
            return w
    return None


@pytest.fixture(scope="module", autouse=True)
def persistent_wineserver():
    """One wineserver for the whole module. By default it exits a moment after its last program, and a program
    starting just then loses it ("wine client error: recvmsg: Connection reset by peer"), which a busy machine
    running hundreds of short test programs hits now and then."""
    server = wineserver() if BUILD else None
    if not server:
        yield
        return
    env = dict(os.environ, WINEPREFIX=os.environ.get("WINEPREFIX", os.path.join(top(), "wine")))
    os.makedirs(env["WINEPREFIX"], exist_ok=True)
    subprocess.run([server, "-p"], env=env, check=False)  # -p: persistent until killed; returns once started
    # Wine's own services (winedevice.exe and the like) start with the first program and live as long as the
    # server: started here with no output, or they would hold ctest's output pipe open and ctest would wait for
    # its end forever.
    subprocess.run([wine_run(), "cmd", "/c", "exit"], env=env, stdin=subprocess.DEVNULL,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
    try:
        yield
    finally:
        subprocess.run([server, "-k"], env=env, check=False)


def host_coverbal():
    module_dir = os.environ.get("COVERBAL_MODULE_DIR", os.path.join(ROOT, "build", "native"))
    exe = os.path.join(module_dir, "coverbal")
    if not os.path.exists(exe):
        pytest.fail("no Linux coverbal at %s to compare with" % exe)
    return exe


# ---- Windows, under Wine --------------------------------------------------------------------------------------

def test_windows_unit_tests_pass_under_wine():
    require_wine()
    b = platform_build("windows-x64")
    # A failing test is run again, up to three runs: under load Wine now and then loses a program as it starts
    # (no output at all, or "wine client error"); a real failure fails every run.
    proc = subprocess.run(["ctest", "--test-dir", b, "--output-on-failure", "-j", str(os.cpu_count() or 2),
                           "--repeat", "until-pass:3"],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, errors="replace")
    tail = proc.stdout[-6000:]
    assert proc.returncode == 0, tail
    # "100% tests passed out of N" when all pass ("N% tests passed, K tests failed out of N" otherwise).
    m = re.search(r"(\d+)% tests passed(?:, (\d+) tests failed)? out of (\d+)", proc.stdout)
    assert m and int(m.group(2) or 0) == 0 and int(m.group(3)) > 300, tail


def read_bvh_motion(path):
    """(channel kinds per column, frames [F][C]) of a BVH file."""
    kinds, frames, in_motion = [], [], False
    with open(path) as f:
        for line in f:
            words = line.split()
            if not words:
                continue
            if words[0] == "CHANNELS":
                kinds += words[2:2 + int(words[1])]
            elif words[0] == "MOTION":
                in_motion = True
            elif in_motion and not words[0].startswith(("Frames", "Frame")):
                frames.append([float(w) for w in words])
    return kinds, frames


def test_windows_generate_matches_linux():
    require_wine()
    exe = os.path.join(platform_build("windows-x64"), "native", "coverbal.exe")
    speech = os.path.join(ROOT, "assets", "speech", "jfk.flac")
    model = os.path.join(ROOT, "addon", "coverbal", "models", "demo.cvb")
    with tempfile.TemporaryDirectory(prefix="coverbal_wine_") as tmp:
        outs = {}
        for name, cmd in (("linux", [host_coverbal()]), ("windows", [wine_run(), exe])):
            bvh, labels = os.path.join(tmp, name + ".bvh"), os.path.join(tmp, name + ".csv")
            proc = subprocess.run(cmd + ["generate", model, speech, "-o", bvh, "--labels-out", labels,
                                         "--progress", "none"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                  text=True, errors="replace")
            assert proc.returncode == 0, "%s: %s" % (name, proc.stdout[-3000:])
            outs[name] = (bvh, labels)
        rows = {}
        for name, (_bvh, labels) in outs.items():
            with open(labels) as f:
                rows[name] = [line.rstrip("\r\n").split(",") for line in f if line.strip()]
        assert len(rows["linux"]) == len(rows["windows"]) > 100
        label_col = rows["linux"][0].index("label")
        assert [r[label_col] for r in rows["linux"]] == [r[label_col] for r in rows["windows"]]
        kinds, linux = read_bvh_motion(outs["linux"][0])
        kinds_w, windows = read_bvh_motion(outs["windows"][0])
        assert kinds == kinds_w and len(linux) == len(windows) > 100
        worst_rad, worst_pos = 0.0, 0.0
        for a, b in zip(linux, windows):
            for k, x, y in zip(kinds, a, b):
                if k.endswith("rotation"):
                    worst_rad = max(worst_rad, math.radians(abs(x - y)))
                else:
                    worst_pos = max(worst_pos, abs(x - y))
        print("largest difference: %.3g rad, %.3g position units" % (worst_rad, worst_pos))
        assert worst_rad <= 1e-4
        assert worst_pos <= 1e-3


def vmc_frames(lines):
    """oscdump lines of VMC bundles -> [(time, {name: [7 floats]})] per frame, in the order sent."""
    frames = []
    for line in lines:
        words = line.split()
        if len(words) < 3:
            continue
        if words[1] == "/VMC/Ext/T":
            frames.append((float(words[3]), {}))
        elif words[1] == "/VMC/Ext/Bone/Pos" and frames:
            frames[-1][1][words[3].strip('"')] = [float(w) for w in words[4:11]]
    return frames


def test_windows_stream_sends_vmc_like_linux():
    """coverbal.exe stream under Wine, raw samples piped in, VMC out over UDP to liblo's oscdump on this machine:
    the same frames, bones and values as the Linux build's to another oscdump."""
    require_wine()
    from osc_support import OscDump
    exe = os.path.join(platform_build("windows-x64"), "native", "coverbal.exe")
    model = os.path.join(ROOT, "addon", "coverbal", "models", "demo.cvb")
    raw = subprocess.run(["ffmpeg", "-v", "error", "-i", os.path.join(ROOT, "assets", "speech", "jfk.flac"), "-t", "3",
                          "-f", "s16le", "-ac", "1", "-ar", "16000", "-"], check=True, stdout=subprocess.PIPE,
                         timeout=120).stdout
    got = {}
    for name, cmd in (("linux", [host_coverbal()]), ("windows", [wine_run(), exe])):
        dump = OscDump()
        try:
            proc = subprocess.run(cmd + ["stream", model, "--out", "vmc://127.0.0.1:%d" % dump.port], input=raw,
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=300)
            assert proc.returncode == 0, "%s: %s" % (name, proc.stdout.decode(errors="replace")[-3000:])
            out = proc.stdout.decode(errors="replace")
            m = re.search(r"(\d+) model frames", out)
            assert m, out
            frames = 2 * int(m.group(1)) - 1  # 30 fps poses from the model's 15 fps frames
            # The last frame's time, then its last bone, close the wait.
            lines = dump.until(lambda line: line.endswith("/VMC/Ext/T f %.6f" % ((frames - 1) / 30)))
            lines += dump.until(lambda line: "LeftHand" in line)
            got[name] = vmc_frames(lines)
        finally:
            dump.close()
    linux, windows = got["linux"], got["windows"]
    assert len(windows) == len(linux) > 80
    worst = 0.0
    for (ta, a), (tb, b) in zip(linux, windows):
        assert ta == tb and set(a) == set(b) and "RightHand" in a
        worst = max(worst, max(abs(x - y) for k in a for x, y in zip(a[k], b[k])))
    print("largest difference of a VMC value: %.3g" % worst)
    assert worst <= 1e-4


def test_windows_stream_opens_a_sound_device_under_wine(tmp_path):
    """coverbal.exe stream --input device under Wine: PortAudio's MME host API finds the capture device Wine makes of
    an ALSA device (ALSA's file plugin, defined in a temporary HOME's .asoundrc, so the machine's sound setup is not
    touched), opens it and streams from it until --seconds; a missing device is refused naming the ones there are.
    What the samples hold is not checked: Wine's ALSA capture delivers silence from the file plugin (Linux's
    PortAudio reads the same device's samples exactly: test_stream_cli.py)."""
    require_wine()
    exe = os.path.join(platform_build("windows-x64"), "native", "coverbal.exe")
    model = os.path.join(ROOT, "addon", "coverbal", "models", "demo.cvb")
    raw = tmp_path / "speech.raw"
    raw.write_bytes(bytes(2 * 16000 * 6))
    home = tmp_path / "home"
    home.mkdir()
    (home / ".asoundrc").write_text('pcm.!default {\n  type file\n  slave.pcm "null"\n  file "/dev/null"\n'
                                    '  infile "%s"\n  format "raw"\n}\n' % raw)
    # Wine tries PulseAudio before ALSA: a server it cannot reach (and none autospawned) leaves it the ALSA device.
    env = dict(os.environ, HOME=str(home), PULSE_SERVER="unix:%s" % (tmp_path / "no_pulse"))
    (home / ".config" / "pulse").mkdir(parents=True)
    (home / ".config" / "pulse" / "client.conf").write_text("autospawn = no\n")
    listed = subprocess.run([wine_run(), exe, "stream", model, "--list-devices"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, errors="replace", timeout=300)
    assert listed.returncode == 0, listed.stderr[-2000:]
    inputs = [line.split("\t")[0] for line in listed.stdout.splitlines() if "\tMME\t" in line]
    if "In: default" not in inputs:
        pytest.skip("Wine made no capture device of the ALSA device here (PortAudio lists: %s)"
                    % (listed.stdout.strip() or "nothing"))
    proc = subprocess.run([wine_run(), exe, "stream", model, "--input", "device:In: default", "--rate", "16000",
                           "--seconds", "2"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          errors="replace", timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "device 'In: default'" in proc.stderr
    frames = [line for line in proc.stdout.splitlines() if line.startswith("{")]
    assert abs(len(frames) - 60) <= 2, len(frames)
    proc = subprocess.run([wine_run(), exe, "stream", model, "--input", "device:no_such_device"], env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, errors="replace", timeout=300)
    assert proc.returncode == 1 and "no such input device" in proc.stderr and "In: default" in proc.stderr


class PrivatePulse:
    """A PulseAudio server of the test's own (its runtime folder and HOME in tmp_path, so the machine's sound setup
    is not touched): a null sink whose monitor is the default source, and the speech played into the sink over and
    over until stop(), so that a capture from the monitor hears it whenever it starts."""

    SINK = "coverbal_speech"
    DESCRIPTION = "Coverbal_speech"

    def __init__(self, tmp_path, speech):
        for tool in ("pulseaudio", "pactl", "pacat"):
            if not shutil.which(tool):
                pytest.skip("%s is not installed (scripts/apt-packages-test.txt has pulseaudio and pulseaudio-utils)"
                            % tool)
        run = tmp_path / "pulse_run"
        run.mkdir(mode=0o700)
        home = tmp_path / "pulse_home"
        home.mkdir()
        self.env = dict(os.environ, XDG_RUNTIME_DIR=str(run), HOME=str(home),
                        PULSE_SERVER="unix:%s" % (run / "pulse" / "native"))
        self.log = open(tmp_path / "pulse.log", "wb")
        self.server = subprocess.Popen(
            ["pulseaudio", "-n", "--daemonize=no", "--exit-idle-time=-1", "--disallow-exit", "--log-target=stderr",
             "-L", "module-null-sink sink_name=%s sink_properties=device.description=%s" % (self.SINK, self.DESCRIPTION),
             "-L", "module-native-protocol-unix"], env=self.env, stdout=self.log, stderr=subprocess.STDOUT)
        self.player = None
        self.feeding = False
        # Ready once it answers (pactl fails until the socket is up); a server that exits is a failure to start.
        while subprocess.run(["pactl", "info"], env=self.env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             timeout=60).returncode != 0:
            if self.server.poll() is not None:
                self.log.close()
                pytest.skip("PulseAudio would not start here: %s"
                            % (tmp_path / "pulse.log").read_text(errors="replace")[-500:])
        subprocess.run(["pactl", "set-default-source", self.SINK + ".monitor"], env=self.env, check=True, timeout=60)
        self.player = subprocess.Popen(["pacat", "--playback", "-d", self.SINK, "--format=s16le", "--rate=16000",
                                        "--channels=1", "--raw"], env=self.env, stdin=subprocess.PIPE,
                                       stderr=subprocess.DEVNULL)
        self.feeding = True
        import threading

        def feed():
            try:
                while self.feeding:  # pacat takes it at the pace it plays, so this blocks in step with the sound
                    self.player.stdin.write(speech)
                    self.player.stdin.flush()
            except (BrokenPipeError, ValueError, OSError):
                pass
        self.feeder = threading.Thread(target=feed, daemon=True)
        self.feeder.start()

    def stop(self):
        self.feeding = False
        for p in (self.player, self.server):
            if p and p.poll() is None:
                p.kill()
                p.wait()
        self.feeder.join(timeout=60)
        self.log.close()


def best_match(played, captured):
    """The largest normalized cross-correlation of captured against the loop of `played` (int16 arrays) over every
    lag in one period: near 1 where the capture holds the speech, near 0 for silence or noise."""
    ref = np.concatenate([played, played[:len(captured)]]).astype(float)
    x = captured.astype(float)
    n = len(ref) + len(x)
    corr = np.fft.irfft(np.fft.rfft(ref, n) * np.fft.rfft(x[::-1], n), n)[len(x) - 1:len(ref)]
    energy = np.sqrt(np.convolve(ref ** 2, np.ones(len(x)), "valid"))
    return float(np.max(corr[:len(energy)] / (energy * np.sqrt(np.sum(x ** 2)) + 1e-9)))


def test_windows_stream_records_the_speech_a_sound_device_hears_under_wine(tmp_path):
    """coverbal.exe stream --input device under Wine, from a capture device that hears real speech: PortAudio's MME
    through Wine's PulseAudio driver, recording the monitor of a private PulseAudio null sink that jfk.flac plays
    into. What --audio-out wrote after its delay is the speech (normalized cross-correlation with it above 0.9), and
    the Linux build given those same samples on standard input makes the same frames, labels and values."""
    require_wine()
    exe = os.path.join(platform_build("windows-x64"), "native", "coverbal.exe")
    model = os.path.join(ROOT, "addon", "coverbal", "models", "demo.cvb")
    speech = subprocess.run(["ffmpeg", "-v", "error", "-i", os.path.join(repo.ASSETS, "speech", "jfk.flac"), "-f",
                             "s16le", "-ac", "1", "-ar", "16000", "-"], check=True, stdout=subprocess.PIPE,
                            timeout=120).stdout
    pulse = PrivatePulse(tmp_path, speech)
    try:
        listed = subprocess.run([wine_run(), exe, "stream", model, "--list-devices"], env=pulse.env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, errors="replace", timeout=300)
        assert listed.returncode == 0, listed.stderr[-2000:]
        device = "Monitor of " + PrivatePulse.DESCRIPTION
        if not any(line.split("\t")[0] == device for line in listed.stdout.splitlines()):
            pytest.skip("Wine made no capture device of the PulseAudio monitor here (PortAudio lists: %s)"
                        % (listed.stdout.strip() or "nothing"))
        heard, poses = tmp_path / "heard.raw", tmp_path / "poses.jsonl"
        proc = subprocess.run([wine_run(), exe, "stream", model, "--input", "device:" + device, "--rate", "16000",
                               "--seconds", "3", "--audio-out", "Z:" + str(heard).replace("/", "\\"),
                               "--out", "Z:" + str(poses).replace("/", "\\")],
                              env=pulse.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              errors="replace", timeout=300)
    finally:
        pulse.stop()
    assert proc.returncode == 0, proc.stderr[-2000:]
    delay = float(re.search(r"paced poses leave ([0-9.]+) s after", proc.stderr).group(1))
    samples = np.frombuffer(heard.read_bytes(), dtype="<i2")
    silence = int(round(delay * 16000))
    np.testing.assert_array_equal(samples[:silence], 0)
    captured = samples[silence:]
    assert len(captured) == 3 * 16000
    assert np.abs(captured).max() > 1000, "the device delivered silence"
    match = best_match(np.frombuffer(speech, dtype="<i2"), captured)
    assert match > 0.9, match
    windows = [json.loads(line) for line in poses.read_text().splitlines()]
    linux = subprocess.run([host_coverbal(), "stream", model], input=captured.tobytes(), stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, timeout=300)
    assert linux.returncode == 0, linux.stderr.decode(errors="replace")[-2000:]
    linux = [json.loads(line) for line in linux.stdout.decode().splitlines()]
    assert len(windows) == len(linux) > 80
    worst = 0.0
    for a, b in zip(linux, windows):
        assert a["frame"] == b["frame"] and a["label"] == b["label"] and set(a["bones"]) == set(b["bones"])
        for name in a["bones"]:
            worst = max(worst, float(np.max(np.abs(np.subtract(a["bones"][name], b["bones"][name])))))
    print("device capture: cross-correlation with the speech %.4f; largest difference from Linux's poses %.3g"
          % (match, worst))
    assert worst <= 1e-4, worst


def stub_python_dll(version, folder):
    """A pythonXY.dll exporting exactly the symbols version's headers declare (functions that do nothing, data
    that is zero), so that the loader resolves every import a module may legitimately have."""
    nodot = version.replace(".", "")
    dev = os.path.join(top(), "python", "windows-x64", version)
    api = [line.split() for line in open(os.path.join(dev, "api.txt")) if line.strip()]
    src = os.path.join(folder, "stub.c")
    with open(src, "w") as f:
        for kind, name in api:
            f.write("__declspec(dllexport) char %s[64];\n" % name if kind == "D" else
                    "__declspec(dllexport) void %s(void) {}\n" % name)
    dll = os.path.join(folder, "python%s.dll" % nodot)
    subprocess.run([os.path.join(top(), "bin", "windows-x64-cc"), "-shared", "-w", "-o", dll, src], check=True)
    return dll


def import_library(folder, dll, symbols):
    """A MinGW import library of `dll` exporting `symbols` (zig dlltool), for the checks' own counter-examples."""
    deffile = os.path.join(folder, dll.rsplit(".", 1)[0] + ".def")
    with open(deffile, "w") as f:
        f.write("LIBRARY %s\nEXPORTS\n%s" % (dll, "".join("  %s\n" % s for s in symbols)))
    implib = os.path.join(folder, "lib%s.a" % dll.rsplit(".", 1)[0])
    subprocess.run([os.path.join(top(), "bin", "windows-x64-dlltool"), "-m", "i386:x86-64", "-d", deffile,
                    "-l", implib], check=True)
    return implib


def pyd_loader(folder):
    """scripts/platforms/pyd_load_check.c built for Windows in folder."""
    loader = os.path.join(folder, "pyd_load_check.exe")
    subprocess.run([os.path.join(top(), "bin", "windows-x64-cc"), "-municode", "-o", loader,
                    os.path.join(PLATFORMS_DIR, "pyd_load_check.c")], check=True)
    return loader


@pytest.mark.parametrize("version", PYTHONS)
def test_windows_module_loads_with_only_declared_python_api(version):
    require_wine()
    nodot = version.replace(".", "")
    pyd = os.path.join(platform_build("windows-x64"), "native", "_coverbal.cp%s-win_amd64.pyd" % nodot)
    assert os.path.exists(pyd), pyd
    with tempfile.TemporaryDirectory(prefix="coverbal_pyd_", dir=BUILD) as tmp:
        stub_python_dll(version, tmp)
        shutil.copy2(pyd, tmp)
        for lib in shipped_libraries("windows-x64"):
            shutil.copy2(lib, tmp)
        loader = pyd_loader(tmp)
        env = dict(os.environ, WINEDEBUG="warn+module", WINEPATH="")
        proc = subprocess.run([wine_run(), loader, os.path.join(tmp, os.path.basename(pyd)), "PyInit__coverbal"],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, errors="replace",
                              env=env, cwd=tmp)
        # The module's own imports and those of what it brings (OpenBLAS, libsndfile); the loader program's C runtime start-up
        # imports a function this Wine lacks (RtlReportSilentProcessExit), which is not the module's business.
        missing = [l for l in proc.stdout.splitlines() if "No implementation" in l and "pyd_load_check.exe" not in l]
        assert not missing, "\n".join(missing[:20])
        assert proc.returncode == 0 and "loaded" in proc.stdout, proc.stdout[-3000:]


def test_the_stub_check_fails_on_an_undeclared_import():
    """The load check above can fail: a module importing a symbol the stub lacks does not load."""
    require_wine()
    with tempfile.TemporaryDirectory(prefix="coverbal_pyd_", dir=BUILD) as tmp:
        stub_python_dll("3.11", tmp)
        src = os.path.join(tmp, "bad.c")
        with open(src, "w") as f:
            f.write("__declspec(dllimport) void PyCoverbal_NotInTheApi(void);\n"
                    "__declspec(dllexport) void *PyInit__coverbal(void) { PyCoverbal_NotInTheApi(); return 0; }\n")
        implib = import_library(tmp, "python311.dll", ["PyCoverbal_NotInTheApi"])
        pyd = os.path.join(tmp, "_coverbal.cp311-win_amd64.pyd")
        subprocess.run([os.path.join(top(), "bin", "windows-x64-cc"), "-shared", "-o", pyd, src, implib], check=True)
        loader = pyd_loader(tmp)
        env = dict(os.environ, WINEDEBUG="warn+module", WINEPATH="")
        proc = subprocess.run([wine_run(), loader, pyd, "PyInit__coverbal"], stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, errors="replace", env=env, cwd=tmp)
        failed = proc.returncode != 0 or any("No implementation" in l and "pyd_load_check.exe" not in l
                                             for l in proc.stdout.splitlines())
        assert failed, proc.stdout


# ---- imports of every binary ----------------------------------------------------------------------------------

def binaries(platform):
    b = platform_build(platform)
    native = os.path.join(b, "native")
    if platform == "windows-x64":
        found = glob.glob(os.path.join(native, "*.exe")) + glob.glob(os.path.join(native, "*.pyd"))
        found += glob.glob(os.path.join(native, "tests", "*.exe"))
        found += shipped_libraries(platform)
    else:
        found = [os.path.join(native, "coverbal")] + glob.glob(os.path.join(native, "_coverbal.*.so"))
        found += [p for p in glob.glob(os.path.join(native, "tests", "test_*")) if os.access(p, os.X_OK)
                  and not os.path.isdir(p)]
        found += shipped_libraries(platform)
    missing = [f for f in found if not os.path.exists(f)]
    assert not missing, "%s: not built: %s" % (platform, missing)
    return sorted(found)


@pytest.mark.parametrize("platform", ALL_PLATFORMS)
def test_binaries_import_only_the_system_python_and_what_is_bundled(platform):
    require_platform(platform)
    files = binaries(platform)
    modules = [f for f in files if "_coverbal." in os.path.basename(f)]
    assert len(modules) == len(PYTHONS), modules
    assert any(os.path.basename(f).startswith("coverbal") and "_coverbal" not in f for f in files), files
    args = []
    for lib in SHIPPED[platform][1]:
        args += ["--bundled", os.path.basename(lib)]
    for v in PYTHONS:
        args += ["--python-api", "%s=%s" % (v, os.path.join(top(), "python", "windows-x64", v, "api.txt"))]
    assert check_binaries.main(args + files) == 0


@pytest.mark.parametrize("platform", ("macos-arm64", "macos-x64"))
def test_macos_sound_input_loads_the_portaudio_an_artist_installs(platform):
    """The macOS module and CLI have sound-device input without linking PortAudio (the import check above: only
    macOS's own libraries and what is bundled): they load it by name, then from Homebrew's and MacPorts' lib folders,
    and say how to install it. (Run on a Mac only by .github/workflows/platforms.yml.)"""
    require_platform(platform)
    users = [f for f in binaries(platform) if os.path.basename(f) == "coverbal" or "_coverbal." in os.path.basename(f)]
    assert len(users) == 1 + len(PYTHONS), users
    for f in users:
        with open(f, "rb") as b:
            data = b.read()
        for wanted in (b"libportaudio.2.dylib", b"/opt/homebrew/lib/", b"/opt/local/lib/", b"brew install portaudio",
                       b"Pa_ReadStream"):
            assert wanted in data, (f, wanted)


def test_the_import_check_refuses_a_foreign_dll():
    """check_binaries fails on what it must: a Windows program linking a MinGW runtime DLL."""
    with tempfile.TemporaryDirectory(prefix="coverbal_imports_", dir=BUILD) as tmp:
        src = os.path.join(tmp, "x.c")
        with open(src, "w") as f:
            f.write("__declspec(dllimport) int foreign(void);\nint main(void) { return foreign(); }\n")
        implib = import_library(tmp, "libwinpthread-1.dll", ["foreign"])
        exe = os.path.join(tmp, "x.exe")
        subprocess.run([os.path.join(top(), "bin", "windows-x64-cc"), "-o", exe, src, implib], check=True)
        assert check_binaries.main([exe]) == 1


# ---- the extension zips ---------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def zips():
    out = os.path.join(BUILD, "platforms", "dist")
    shutil.rmtree(out, ignore_errors=True)
    proc = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "build_extensions.py"), "--build", BUILD,
                           "--skip-linux", "--out-dir", out, "--bpy-build", os.path.join(ROOT, "build")] + list(CHECKED),
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.returncode == 0, proc.stderr[-4000:]
    return [l for l in proc.stdout.splitlines() if l.endswith(".zip")]


TAGS = {"windows_x64": "win_amd64", "macos_arm64": "macosx_11_0_arm64", "macos_x64": "macosx_11_0_x86_64"}
COMPILED = (".so", ".pyd", ".dll", ".dylib", ".exe")


def test_each_platform_zip_holds_only_its_own_wheels(zips):
    names = sorted(os.path.basename(z) for z in zips)
    wanted = [p.replace("-", "_") for p in CHECKED]
    assert len(names) == len(wanted) and all(any(p in n for n in names) for p in wanted), names
    for z in zips:
        platform = next(p for p in TAGS if p in os.path.basename(z))
        with zipfile.ZipFile(z) as f:
            entries = f.namelist()
            wheels = [e for e in entries if e.endswith(".whl")]
            loose = [e for e in entries if e.endswith(COMPILED)]
            assert not loose, "%s holds compiled files outside wheels: %s" % (z, loose)
            assert sorted(re.search(r"-(cp\d+)-", w).group(1) for w in wheels) == ["cp311", "cp313"], wheels
            for w in wheels:
                assert w.endswith("-%s.whl" % TAGS[platform]), "%s holds %s" % (z, w)
                with zipfile.ZipFile(f.open(w)) as wheel:
                    inner = wheel.namelist()
                    compiled = [e for e in inner if e.endswith(COMPILED)]
                    want = ".pyd" if platform.startswith("windows") else "-darwin.so"
                    assert sum(e.endswith(want) for e in compiled) == 1, compiled
                    assert any("licenses/" in e and "sndfile" in e for e in inner), inner[:40]
                    assert any("licenses/" in e and "openblas" in e.lower() for e in inner), inner[:40]
                    # PortAudio (microphone input) is linked into the Windows module only: its notice goes with it.
                    has_portaudio = any("licenses/" in e and "portaudio" in e for e in inner)
                    assert has_portaudio == platform.startswith("windows"), inner[:60]
            # Blender's builder appends the zip's own platform and wheels to its manifest ([build.generated]).
            manifest = tomllib.loads(f.read("blender_manifest.toml").decode())
            generated = manifest["build"]["generated"]
            assert generated["platforms"] == [platform.replace("_", "-")], generated
            assert sorted(os.path.basename(w) for w in generated["wheels"]) == sorted(
                os.path.basename(w) for w in wheels), generated


def test_a_zip_check_would_see_a_foreign_binary(zips, tmp_path):
    """The zip check can fail: a copy of the Windows zip whose cp311 wheel is swapped for the macOS one (same count
    of wheels, same Pythons) is caught by the platform tag alone."""
    win = next(z for z in zips if "windows_x64" in z)
    mac = next(z for z in zips if "macos_arm64" in z)
    bad = tmp_path / os.path.basename(win)
    with zipfile.ZipFile(win) as w, zipfile.ZipFile(mac) as m, zipfile.ZipFile(bad, "w") as b:
        mac_wheel = next(e for e in m.namelist() if e.endswith(".whl") and "-cp311-" in e)
        for e in w.namelist():
            if e.endswith(".whl") and "-cp311-" in e:
                b.writestr(mac_wheel, m.read(mac_wheel))
            else:
                b.writestr(e, w.read(e))
    with pytest.raises(AssertionError, match="holds"):
        test_each_platform_zip_holds_only_its_own_wheels([str(bad)] + [z for z in zips if "windows_x64" not in z])
