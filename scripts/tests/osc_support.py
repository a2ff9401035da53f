# SPDX-License-Identifier: GPL-3.0-or-later
"""A real OSC receiver for the tests of `coverbal stream`'s OSC and VMC output (test_stream_cli.py, and the Windows
build's under Wine in test_platforms.py): liblo's oscdump (Debian's liblo-tools)."""
import queue
import shutil
import socket
import subprocess
import threading

import pytest


class OscDump:
    """liblo's oscdump on a free UDP port, its lines collected by a thread; ready once a probe came through."""

    def __init__(self):
        for tool in ("oscdump", "oscsend"):
            if not shutil.which(tool):
                pytest.skip("%s (Debian's liblo-tools) is not installed" % tool)
        self.lines = queue.Queue()
        for _ in range(20):
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                s.bind(("127.0.0.1", 0))
                self.port = s.getsockname()[1]
            self.proc = subprocess.Popen(["oscdump", "-L", str(self.port)], stdout=subprocess.PIPE,
                                         stderr=subprocess.STDOUT, universal_newlines=True)
            threading.Thread(target=self._read, daemon=True).start()
            if self._probe():
                return
            self.close()
        pytest.fail("oscdump never received a probe on any port tried")

    def _read(self):
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))
        self.lines.put(None)

    def _probe(self):
        while self.proc.poll() is None:  # a port taken meanwhile ends oscdump: try another
            subprocess.run(["oscsend", "127.0.0.1", str(self.port), "/probe", "i", "1"], check=True, timeout=60)
            try:
                line = self.lines.get(timeout=2)  # a probe lost before oscdump listened is sent again
            except queue.Empty:
                continue
            if line is None:
                return False
            if "/probe" in line:
                return True
        return False

    def until(self, predicate):
        """Lines up to and including the first that satisfies predicate."""
        got = []
        while True:
            line = self.lines.get(timeout=120)
            assert line is not None, "oscdump ended"
            got.append(line)
            if predicate(line):
                return got

    def close(self):
        self.proc.kill()
        self.proc.wait()
