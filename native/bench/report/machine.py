"""The machine, software and commit a report was made on."""
import datetime
import os
import subprocess


def _first_line(cmd):
    try:
        return subprocess.run(cmd, capture_output=True, text=True).stdout.splitlines()[0].strip()
    except (OSError, IndexError):
        return "unknown"


def describe(root, blender="blender"):
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(l.split(":", 1)[1].strip() for l in f if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    dirty = _first_line(["git", "-C", root, "status", "--porcelain", "--untracked-files=no"])
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "compiler": _first_line(["c++", "--version"]),
        "blender": _first_line([blender, "--version"]),
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "commit": _first_line(["git", "-C", root, "rev-parse", "--short", "HEAD"]) +
                  (" (with uncommitted changes)" if dirty not in ("", "unknown") else ""),
        "load": open("/proc/loadavg").read().split()[:3] if os.path.exists("/proc/loadavg") else [],
    }
