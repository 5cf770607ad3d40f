#!/usr/bin/env python3
"""Runs a list of `dem run` jobs a few at a time, resumably: the ensemble runner.

Usage: bench/ensemble/run.py JOBS.json OUT_DIR [--dem PATH] [--workers N]
                             [--threads T] [--checkpoint-every S]

JOBS.json is a list of {"name": NAME, "spec": RUN_SPEC}; a spec's
oedometer.sample may be {"job": OTHER_NAME}: the finished result.h5 of that
job (which must come earlier in the list; the job waits for it, and fails if
that job failed). Each job runs as `dem run SPEC --out OUT/NAME --threads T`,
with its NDJSON in OUT/NAME.ndjson and its stderr in OUT/NAME.log.

Re-running is safe and resumes:
  - a job whose result.h5 exists and whose NDJSON ends with a summary is done;
  - a job with OUT/NAME/checkpoint continues with --resume (NDJSON appended;
    readers keep the last row of each step);
  - a job whose spec changed since it started is refused (remove OUT/NAME*).
Two runners on one OUT_DIR do not take the same job (OUT/NAME.lock holds the
pid of the runner that has it). SIGTERM or Ctrl-C stops the running engines
with SIGTERM, so each writes its checkpoint first.

Defaults: --dem build/bin/dem, --workers 2, --threads 1 (two single-thread runs
use two cores better than one two-thread run), --checkpoint-every 300.
"""
import argparse
import json
import os
import signal
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def finished(out, name):
    nd = os.path.join(out, name + ".ndjson")
    if not os.path.exists(os.path.join(out, name, "result.h5")) or not os.path.exists(nd):
        return False
    last = None
    with open(nd, "rb") as f:
        for line in f:
            if line.strip():
                last = line
    try:
        return last is not None and json.loads(last).get("type") == "summary"
    except ValueError:
        return False


def failed(out, name):
    return os.path.exists(os.path.join(out, name + ".failed"))


def resolve(spec, out):
    """The spec with {"job": NAME} samples replaced by that job's result file."""
    spec = json.loads(json.dumps(spec))
    sample = spec.get("oedometer", {}).get("sample", {})
    if isinstance(sample, dict) and "job" in sample:
        spec["oedometer"]["sample"] = {"file": os.path.join(out, sample["job"], "result.h5")}
    return spec


def parent_of(spec):
    sample = spec.get("oedometer", {}).get("sample", {})
    return sample.get("job") if isinstance(sample, dict) else None


def take(out, name):
    """Atomically takes the job's lock; False if a live runner holds it."""
    lock = os.path.join(out, name + ".lock")
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            os.write(fd, str(os.getpid()).encode())
            os.close(fd)
            return True
        except FileExistsError:
            try:
                pid = int(open(lock).read().strip() or "0")
                os.kill(pid, 0)
                return False  # alive
            except (ValueError, ProcessLookupError, PermissionError):
                os.unlink(lock)  # stale: its runner is gone
    return False


def release(out, name):
    try:
        os.unlink(os.path.join(out, name + ".lock"))
    except FileNotFoundError:
        pass


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("jobs")
    ap.add_argument("out")
    ap.add_argument("--dem", default=os.path.join(ROOT, "build", "bin", "dem"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--checkpoint-every", type=float, default=300)
    a = ap.parse_args()
    jobs = json.load(open(a.jobs))
    names = [j["name"] for j in jobs]
    if len(set(names)) != len(names):
        sys.exit("run.py: job names must be unique")
    os.makedirs(a.out, exist_ok=True)
    if not os.access(a.dem, os.X_OK):
        sys.exit("run.py: no engine at %s" % a.dem)

    running = {}  # name -> Popen
    stopping = []

    def stop(sig, _frame):
        stopping.append(sig)
        for p in running.values():
            p.send_signal(signal.SIGTERM)

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)

    def start(job):
        name = job["name"]
        spec = resolve(job["spec"], a.out)
        spec_path = os.path.join(a.out, name + ".spec.json")
        text = json.dumps(spec, indent=2, sort_keys=True) + "\n"
        if os.path.exists(spec_path) and open(spec_path).read() != text:
            print("run.py: %s: its spec changed since it started; remove %s* to run it anew"
                  % (name, os.path.join(a.out, name)), file=sys.stderr)
            release(a.out, name)
            return False
        with open(spec_path, "w") as f:
            f.write(text)
        cmd = [a.dem, "run", spec_path, "--out", os.path.join(a.out, name),
               "--threads", str(a.threads), "--checkpoint-every", str(a.checkpoint_every)]
        resume = os.path.exists(os.path.join(a.out, name, "checkpoint"))
        if resume:
            cmd.append("--resume")
        env = dict(os.environ, OMP_NUM_THREADS=str(a.threads))
        nd = open(os.path.join(a.out, name + ".ndjson"), "ab" if resume else "wb")
        log = open(os.path.join(a.out, name + ".log"), "ab")
        print("%s start %s%s" % (time.strftime("%H:%M:%S"), name, " (resume)" if resume else ""),
              flush=True)
        running[name] = subprocess.Popen(cmd, stdout=nd, stderr=log, env=env)
        running[name].t0 = time.time()
        return True

    pending = [j for j in jobs if not finished(a.out, j["name"])]
    while (pending or running) and not stopping:
        for name, p in list(running.items()):
            rc = p.poll()
            if rc is None:
                continue
            del running[name]
            took = time.time() - p.t0
            if rc == 0:
                print("%s done  %s in %.0f s" % (time.strftime("%H:%M:%S"), name, took), flush=True)
            elif rc in (128 + signal.SIGTERM, 128 + signal.SIGINT):
                print("%s stopped %s (checkpointed)" % (time.strftime("%H:%M:%S"), name), flush=True)
            else:
                open(os.path.join(a.out, name + ".failed"), "w").write("exit %d\n" % rc)
                print("%s FAILED %s (exit %d; see %s.log)" % (time.strftime("%H:%M:%S"), name, rc,
                                                               os.path.join(a.out, name)), flush=True)
            release(a.out, name)
        for job in list(pending):
            if len(running) >= a.workers:
                break
            name, parent = job["name"], parent_of(job["spec"])
            if failed(a.out, name):
                pending.remove(job)
                continue
            if parent and failed(a.out, parent):
                open(os.path.join(a.out, name + ".failed"), "w").write("sample job %s failed\n" % parent)
                pending.remove(job)
                continue
            if parent and not finished(a.out, parent):
                continue
            if finished(a.out, name):
                pending.remove(job)
                continue
            if take(a.out, name):
                pending.remove(job)
                if not start(job):
                    continue
        time.sleep(1)
    for name, p in running.items():
        p.wait()
        release(a.out, name)
    return 1 if stopping else 0


if __name__ == "__main__":
    sys.exit(main())
