"""A real dem-server for the Python tests: on a free loopback port (--port 0, the port
read from its log line), with a fresh data folder, stopped (SIGTERM) at the end.
The binaries come from $TUBE_BIN_DIR (ctest sets it), else build/bin of the tree."""

import os
import re
import shutil
import subprocess
import tempfile
import time
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", "..", ".."))


def bin_dir():
    return os.environ.get("TUBE_BIN_DIR") or os.path.join(ROOT, "build", "bin")


class DemServer:
    def __init__(self, *args):
        exe = os.path.join(bin_dir(), "dem-server")
        if not os.access(exe, os.X_OK):
            raise RuntimeError(f"{exe} is missing: build first (cmake --build build)")
        self.dir = tempfile.mkdtemp(prefix="tube-python-")
        self.log_path = os.path.join(self.dir, "server.log")
        self.log = open(self.log_path, "w+")
        self.proc = subprocess.Popen([exe, "--port", "0", "--data", os.path.join(self.dir, "data"),
                                      "--checkpoint-every", "0", "--cancel-grace", "1", *args],
                                     stdout=self.log, stderr=subprocess.STDOUT)
        end = time.monotonic() + 60
        self.url = None
        while time.monotonic() < end and self.url is None:
            with open(self.log_path) as f:
                m = re.search(r"listening on (http://127\.0\.0\.1:\d+) \(", f.read())
            if m:
                self.url = m.group(1)
            elif self.proc.poll() is not None:
                raise RuntimeError("dem-server exited at start:\n" + open(self.log_path).read())
            else:
                time.sleep(0.05)
        if self.url is None:
            self.stop()
            raise RuntimeError("dem-server did not start:\n" + open(self.log_path).read())
        while time.monotonic() < end:
            try:
                urllib.request.urlopen(self.url + "/health", timeout=2).read()
                return
            except OSError:
                time.sleep(0.05)
        self.stop()
        raise RuntimeError("dem-server did not answer /health")

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.close()
        if not os.environ.get("TUBE_KEEP_TEST_DIRS"):
            shutil.rmtree(self.dir, ignore_errors=True)
