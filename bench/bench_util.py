# SPDX-License-Identifier: MIT
"""Shared helpers for the bench/run_*.sh drivers (Python 3 standard library only).

Reads the run tables written by bench_common.sh's bench_run (tab-separated:
case, run, rc, wall_ms, maxrss_kb, report, log, command) and the bluenoise report JSONs.
"""
import json
import os
import platform
import statistics
import subprocess
import time

STAGES = ["load", "repair", "subdivide", "classify", "sample", "write", "total"]


def read_runs(tsv):
    runs = []
    if not os.path.exists(tsv):
        return runs
    with open(tsv) as f:
        for line in f:
            line = line.rstrip("\n")
            if not line:
                continue
            parts = line.split("\t")
            while len(parts) < 8:
                parts.append("")
            case, run, rc, wall, rss, report, log, cmd = parts[:8]
            r = {"case": case, "run": run, "rc": int(rc), "wall_ms": float(wall),
                 "maxrss_kb": int(rss) if rss else None, "report_path": report, "log": log,
                 "command": cmd, "report": None}
            if r["rc"] == 0 and report and os.path.exists(report):
                try:
                    with open(report) as rf:
                        r["report"] = json.load(rf)
                except ValueError as e:
                    r["rc"] = -1
                    r["error"] = "unreadable report: %s" % e
            elif r["rc"] == 0 and report:
                r["rc"] = -1
                r["error"] = "no report written"
            if r["rc"] != 0 and "error" not in r:
                r["error"] = "exit %d: %s" % (r["rc"], log_tail(log) or cmd)
            runs.append(r)
    return runs


def log_tail(path, n=1):
    try:
        with open(path, errors="replace") as f:
            lines = [l.strip() for l in f if l.strip()]
        return " | ".join(lines[-n:])[:300]
    except OSError:
        return ""


def med(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def mn(xs):
    xs = [x for x in xs if x is not None]
    return min(xs) if xs else None


def mx(xs):
    xs = [x for x in xs if x is not None]
    return max(xs) if xs else None


def summarize(runs):
    """Median/min per stage, of the wall time, and median/max of the peak RSS over the OK runs."""
    ok = [r for r in runs if r["rc"] == 0 and r["report"] is not None]
    out = {"runs": len(runs), "runs_ok": len(ok),
           "failures": [{"run": r["run"], "error": r.get("error", "")} for r in runs if r not in ok]}
    if not ok:
        return out
    st = {}
    for s in STAGES:
        vals = [r["report"].get("timings_ms", {}).get(s) for r in ok]
        st[s] = {"median": med(vals), "min": mn(vals)}
    out["stages_ms"] = st
    out["wall_ms"] = {"median": med([r["wall_ms"] for r in ok]), "min": mn([r["wall_ms"] for r in ok])}
    rss = [r["report"].get("peak_rss_bytes") for r in ok]
    out["peak_rss_bytes"] = {"median": med(rss), "max": mx(rss)}
    trss = [r["maxrss_kb"] * 1024 if r["maxrss_kb"] else None for r in ok]
    out["time_maxrss_bytes"] = {"median": med(trss), "max": mx(trss)}
    rep = ok[-1]["report"]
    out["m_sub_vertices"] = rep.get("subdivided", {}).get("vertices")
    out["m_sub_triangles"] = rep.get("subdivided", {}).get("triangles")
    out["input_vertices"] = rep.get("input", {}).get("vertices")
    out["input_triangles"] = rep.get("input", {}).get("triangles")
    out["count"] = {"median": med([r["report"].get("samples", {}).get("count") for r in ok]),
                    "min": mn([r["report"].get("samples", {}).get("count") for r in ok]),
                    "max": mx([r["report"].get("samples", {}).get("count") for r in ok])}
    out["parameters"] = rep.get("parameters")
    out["command"] = ok[-1]["command"]
    return out


def git_commit(repo):
    try:
        c = subprocess.run(["git", "-C", repo, "rev-parse", "--short", "HEAD"], capture_output=True,
                           text=True, timeout=10).stdout.strip()
        # bench/results/ is rewritten by the runs themselves: it does not make the code dirty.
        d = subprocess.run(["git", "-C", repo, "status", "--porcelain", "--untracked-files=no",
                            "--", ".", ":!bench/results"],
                           capture_output=True, text=True, timeout=10).stdout.strip()
        return c + ("-dirty" if d else "")
    except Exception:
        return "unknown"


def machine(repo):
    cpu = ""
    try:
        cpu = next(l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name"))
    except Exception:
        pass
    mem = ""
    try:
        kb = int(next(l.split()[1] for l in open("/proc/meminfo") if l.startswith("MemTotal")))
        mem = "%.1f GiB" % (kb / 1048576)
    except Exception:
        pass
    return {"date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "nproc": os.cpu_count(), "cpu": cpu,
            "memory": mem, "kernel": platform.release(), "git_commit": git_commit(repo)}


def f(x, nd=1):
    if x is None:
        return "—"
    if isinstance(x, float) and nd is not None:
        return "%.*f" % (nd, x)
    return str(x)


def mib(b):
    return "—" if b is None else "%.1f" % (b / 1048576)


def md_table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for r in rows:
        out.append("| " + " | ".join(str(c) for c in r) + " |")
    return "\n".join(out)


def dump(path, obj):
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as fh:
        json.dump(obj, fh, indent=1)
        fh.write("\n")
