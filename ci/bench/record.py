"""Writes ci/bench/results/NAME.json from the METRIC lines of one benchmark run.

    record.py NAME SCRIPT METRICS_FILE [ARGUMENT ...]

A METRIC line is `METRIC <name> <value> <unit> [(note)]`. The file holds the script and its
arguments, the UTC date, the commit (and whether the measured code had uncommitted changes: ci/bench/ aside), the
machine (CPU model, cores, memory, load averages at the end) and the metrics in the order printed. It is written
whole to a temporary file and renamed, so a failed run leaves the previous result.
"""
import datetime
import json
import os
import subprocess
import sys


def git(*args):
    try:
        return subprocess.run(["git", *args], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def machine():
    cpu = ""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = 0.0
    try:
        for line in open("/proc/meminfo"):
            if line.startswith("MemTotal"):
                mem = int(line.split()[1]) / 2**20
    except OSError:
        pass
    try:
        load = [float(x) for x in open("/proc/loadavg").read().split()[:3]]
    except (OSError, ValueError):
        load = []
    # The load averages over 1, 5 and 15 minutes when the run ended: above the run's own
    # ranks, something else shared the machine.
    return {"cpu": cpu, "cores": os.cpu_count(), "memory_gib": round(mem, 1), "load_average": load}


def parse(path):
    metrics = []
    for line in open(path):
        words = line.split(None, 4)
        if len(words) < 4 or words[0] != "METRIC":
            continue
        try:
            value = float(words[2])
        except ValueError:
            sys.exit(f"record.py: {path}: metric {words[1]}: value {words[2]!r} is not a number")
        note = words[4].strip() if len(words) > 4 else ""
        if note.startswith("(") and note.endswith(")"):
            note = note[1:-1]
        metrics.append({"name": words[1], "value": value, "unit": words[3], "note": note})
    return metrics


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    name, script, path, args = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
    metrics = parse(path)
    if not metrics:
        sys.exit(f"record.py: {script} printed no METRIC line; nothing recorded")
    result = {
        "benchmark": name,
        "script": os.path.relpath(script),
        "arguments": args,
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%MZ"),
        "commit": git("rev-parse", "--short", "HEAD"),
        # Changes to the measured code: the recorder and its results do not count.
        "uncommitted_changes": bool(
            git("status", "--porcelain", "--untracked-files=no", "--", ".", ":!ci/bench")
        ),
        "machine": machine(),
        "metrics": metrics,
    }
    out = os.path.join("ci", "bench", "results", f"{name}.json")
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with open(out + ".part", "w") as f:
        json.dump(result, f, indent=1)
        f.write("\n")
    os.replace(out + ".part", out)
    print(f"recorded {out}", file=sys.stderr)


main()
