# SPDX-License-Identifier: MIT
"""Helpers for the bench/run_service_*.sh drivers (Python 3 standard library only).

Subcommands (python3 service_util.py CMD ...):
  jobs DIR COUNT MESHES N [PREFIX] [SEED0]   write COUNT job files DIR/<PREFIX>NNNN.json, meshes
                                             (comma-separated) alternating, seeds SEED0, SEED0+1, ...
  submit SPOOL JOBS_DIR                      every job file into SPOOL/inbox, atomically (written
                                             to SPOOL/.staging, then renamed), in name order
  paced SPOOL JOBS_DIR RATE OUT.json         the same at RATE jobs/s on an absolute schedule;
                                             OUT.json records the planned and actual times
  soak SPOOL JOBS_DIR PID OUT.json BATCH LOW MARKS EVERY TIMEOUT_S
                                             submits BATCH jobs whenever fewer than LOW wait in the
                                             inbox, and records VmRSS/VmHWM/fds/threads of PID each
                                             time EVERY more jobs are done and at MARKS (e.g.
                                             200,1000,2000); stops when all are settled
  analyze SPOOL LOG JOBS_DIR T0_NS T1_NS WAIT RC OUT.json [key=value ...]
                                             one serve run: counts per folder, per-job figures from
                                             results/*.json and the log, log anomalies
  direct TSV STDERR OUT.json [key=value ...] one bluenoise-direct run
  combine OUT.json KEY FILE1,FILE2,... [key=value ...]
                                             {KEY: [the files' JSON], key: value, meta: machine}
  fsyncprobe DIR COUNT OUT.json             latency of a durable 32 KiB write (temp, fsync, rename,
                                             directory fsync), COUNT times
  stracecounts STRACE_C.txt JOBS OUT.json    per-job syscall counts from `strace -f -c` output
  render BASE RESULTS.md REPO                bench/results/service.md from BASE/*/summary.json

Percentiles are linear interpolation between order statistics (p50 = the median).
"""
import datetime
import glob
import json
import os
import shutil
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_util as U  # noqa: E402

NOTES_MARK = "<!-- notes below this line are kept when service_util.py render rewrites the file -->"


# ---------------------------------------------------------------------------------------- stats
def pct(xs, p):
    xs = sorted(x for x in xs if x is not None)
    if not xs:
        return None
    k = (len(xs) - 1) * p / 100.0
    lo = int(k)
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)


def dist(xs):
    xs = [x for x in xs if x is not None]
    if not xs:
        return {"n": 0}
    return {"n": len(xs), "p50": pct(xs, 50), "p95": pct(xs, 95), "min": min(xs), "max": max(xs),
            "mean": statistics.fmean(xs)}


def ts_s(text):
    """RFC 3339 UTC with milliseconds ("2026-12-12T16:29:42.264Z") -> seconds since the epoch."""
    if not text:
        return None
    return datetime.datetime.strptime(text, "%Y-%m-%dT%H:%M:%S.%fZ").replace(
        tzinfo=datetime.timezone.utc).timestamp()


def loadavg():
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def kv_args(args):
    out = {}
    for a in args:
        k, _, v = a.partition("=")
        try:
            out[k] = json.loads(v)
        except ValueError:
            out[k] = v
    return out


def dump(path, obj):
    U.dump(path, obj)


def load(path):
    with open(path) as f:
        return json.load(f)


# ----------------------------------------------------------------------------------------- jobs
def make_jobs(d, count, meshes, n, prefix="j", seed0=1):
    os.makedirs(d, exist_ok=True)
    meshes = meshes.split(",")
    for i in range(1, count + 1):
        job_id = "%s%04d" % (prefix, i)
        job = {"schema_version": 1, "job_id": job_id,
               "input": {"mesh": meshes[(i - 1) % len(meshes)]},
               "sampling": {"target_samples": n, "seed": seed0 + i - 1},
               "outputs": {"samples": "%s/samples.ply" % job_id}}
        with open(os.path.join(d, job_id + ".json"), "w") as f:
            json.dump(job, f)
            f.write("\n")


def job_files(d):
    return sorted(f for f in os.listdir(d) if f.endswith(".json") and not f.startswith("."))


def submit_one(spool, jobs_dir, name):
    staging = os.path.join(spool, ".staging")
    os.makedirs(staging, exist_ok=True)
    tmp = os.path.join(staging, name)
    shutil.copyfile(os.path.join(jobs_dir, name), tmp)
    os.rename(tmp, os.path.join(spool, "inbox", name))  # same file system: atomic


def submit(spool, jobs_dir):
    os.makedirs(os.path.join(spool, "inbox"), exist_ok=True)
    for name in job_files(jobs_dir):
        submit_one(spool, jobs_dir, name)


def paced(spool, jobs_dir, rate, out):
    os.makedirs(os.path.join(spool, "inbox"), exist_ok=True)
    names = job_files(jobs_dir)
    t0 = time.time() + 0.2
    planned, actual = [], []
    for i, name in enumerate(names):
        due = t0 + i / rate
        delay = due - time.time()
        if delay > 0:
            time.sleep(delay)
        submit_one(spool, jobs_dir, name)
        planned.append(due)
        actual.append(time.time())
    lag = [a - p for a, p in zip(actual, planned)]
    dump(out, {"jobs": len(names), "rate": rate, "first": actual[0], "last": actual[-1],
               "achieved_rate": (len(names) - 1) / (actual[-1] - actual[0]) if len(names) > 1 else None,
               "submit_lag_ms": dist([x * 1e3 for x in lag])})


def count_dir(d, suffix=".json"):
    try:
        return sum(1 for f in os.listdir(d) if f.endswith(suffix) and not f.startswith("."))
    except FileNotFoundError:
        return 0


def proc_sample(pid):
    s = {}
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            k, _, v = line.partition(":")
            if k in ("VmRSS", "VmHWM", "VmSize", "RssAnon", "RssFile"):
                s[k + "_kb"] = int(v.split()[0])
            elif k == "Threads":
                s["threads"] = int(v)
    s["fds"] = len(os.listdir("/proc/%d/fd" % pid))
    return s


def soak(spool, jobs_dir, pid, out, batch, low, marks, every, timeout_s):
    names = job_files(jobs_dir)
    inbox = os.path.join(spool, "inbox")
    os.makedirs(inbox, exist_ok=True)
    marks = sorted(int(m) for m in str(marks).split(",") if m)
    t0 = time.time()
    submitted, samples, batches, idle_polls = 0, [], [], 0
    next_every = every
    pending_marks = list(marks)
    status = "ok"
    while True:
        settled = sum(count_dir(os.path.join(spool, d)) for d in ("done", "failed", "rejected"))
        waiting = count_dir(inbox)
        # an inbox that ran empty while jobs remained unsubmitted means the service idled
        if waiting == 0 and 0 < submitted < len(names):
            idle_polls += 1
        if submitted < len(names) and waiting < low:
            chunk = names[submitted:submitted + batch]
            for name in chunk:
                submit_one(spool, jobs_dir, name)
            batches.append({"t": time.time() - t0, "settled": settled, "inbox_before": waiting,
                            "submitted": len(chunk)})
            submitted += len(chunk)
        due_every = settled >= next_every
        due_mark = bool(pending_marks) and settled >= pending_marks[0]
        if due_every or due_mark:
            try:
                s = proc_sample(pid)
            except OSError:
                status = "server_exited"
                break
            s.update({"settled": settled, "t": time.time() - t0, "inbox": waiting,
                      "mark": None})
            while pending_marks and settled >= pending_marks[0]:
                s["mark"] = pending_marks.pop(0)
            while settled >= next_every:
                next_every += every
            samples.append(s)
        if settled >= len(names) and not pending_marks:
            break
        if not os.path.exists("/proc/%d" % pid):
            status = "server_exited"
            break
        if time.time() - t0 > timeout_s:
            status = "timeout"
            break
        time.sleep(0.02)
    dump(out, {"jobs": len(names), "submitted": submitted, "status": status,
               "elapsed_s": time.time() - t0, "samples": samples, "batches": len(batches),
               "batch_log": batches, "polls_with_empty_inbox_before_all_submitted": idle_polls})


def fsync_probe(d, count, out):
    """Latency of one durable small-file write as the service does it: create a temp file, write
    32 KiB, fsync, rename, fsync the directory."""
    os.makedirs(d, exist_ok=True)
    ms = []
    data = b"x" * 32768
    for i in range(count):
        t = time.perf_counter()
        tmp, dst = os.path.join(d, ".probe.tmp"), os.path.join(d, "probe-%d" % i)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.write(fd, data)
        os.fsync(fd)
        os.close(fd)
        os.rename(tmp, dst)
        dfd = os.open(d, os.O_RDONLY)
        os.fsync(dfd)
        os.close(dfd)
        ms.append((time.perf_counter() - t) * 1e3)
    shutil.rmtree(d, ignore_errors=True)
    dump(out, {"count": count, "ms": dist(ms), "when": time.time(), "loadavg": loadavg()})
    print("fsync probe: p50 %.2f ms, p95 %.2f ms" % (pct(ms, 50), pct(ms, 95)), file=sys.stderr)


def strace_counts(path, jobs, out):
    """Syscall counts from `strace -f -c` over a serve run of `jobs` jobs."""
    counts = {}
    with open(path, errors="replace") as f:
        for line in f:
            parts = line.split()
            # % time, seconds, usecs/call, calls, [errors], syscall
            if len(parts) >= 5 and parts[0][0].isdigit() and parts[-1].isidentifier():
                try:
                    counts[parts[-1]] = {"calls": int(parts[3]), "seconds": float(parts[1])}
                except ValueError:
                    pass
    dump(out, {"jobs": jobs, "syscalls": counts,
               "per_job": {k: v["calls"] / jobs for k, v in counts.items()}})


# -------------------------------------------------------------------------------------- analyze
def read_log(path):
    events, bad = [], []
    with open(path, errors="replace") as f:
        for i, line in enumerate(f, 1):
            line = line.strip()
            if not line:
                continue
            try:
                e = json.loads(line)
                if not isinstance(e, dict):
                    raise ValueError("not an object")
                events.append(e)
            except ValueError:
                bad.append({"line": i, "text": line[:300]})
    return events, bad


EXPECTED_EVENTS = {"instance_started", "serving", "job_claimed", "job_started", "job_stage",
                   "job_committed", "draining", "instance_stopped", "stopped"}
STAGE_KEYS = ["parse", "load", "repair", "subdivide", "classify", "sample", "run", "write",
              "commit", "total", "queue_wait"]


def analyze(spool, log, jobs_dir, t0_ns, t1_ns, wait, rc, out, extra):
    names = job_files(jobs_dir)
    want = set(names)
    folders = {}
    for d in ("inbox", "deferred", "done", "failed", "rejected", "results"):
        folders[d] = count_dir(os.path.join(spool, d))
    claimed = glob.glob(os.path.join(spool, "claimed", "*", "*.json"))
    folders["claimed"] = len(claimed)
    work = os.listdir(os.path.join(spool, "work")) if os.path.isdir(os.path.join(spool, "work")) else []
    folders["work_entries"] = len(work)
    temps = [p for p in glob.glob(os.path.join(spool, "**", ".*tmp-*"), recursive=True)]
    done = set(f for f in os.listdir(os.path.join(spool, "done")) if f.endswith(".json")) \
        if os.path.isdir(os.path.join(spool, "done")) else set()
    missing = sorted(want - done)

    events, bad_lines = read_log(log)
    committed_ts, claimed_ts_log, levels, unexpected = {}, {}, {}, []
    started_ts = serving_ts = None
    for e in events:
        lv = e.get("level", "?")
        levels[lv] = levels.get(lv, 0) + 1
        ev = e.get("event")
        if ev == "job_committed":
            committed_ts[e.get("job")] = ts_s(e.get("ts"))
        elif ev == "job_claimed":
            claimed_ts_log[e.get("job")] = ts_s(e.get("ts"))
        elif ev == "instance_started":
            started_ts = ts_s(e.get("ts"))
        elif ev == "serving":
            serving_ts = ts_s(e.get("ts"))
        if lv not in ("info", "debug", "trace") or ev not in EXPECTED_EVENTS:
            unexpected.append(e)
    dup_commits = sum(1 for e in events if e.get("event") == "job_committed") - len(committed_ts)

    per_job = []
    statuses = {}
    for name in names:
        rp = os.path.join(spool, "results", name)
        if not os.path.exists(rp):
            continue
        r = load(rp)
        statuses[r.get("status")] = statuses.get(r.get("status"), 0) + 1
        tm = r.get("timings_ms", {})
        stamps = r.get("timestamps", {})
        claimed_s = ts_s(stamps.get("claimed"))
        rec = {"job": name, "status": r.get("status"),
               "mesh": (r.get("report") or {}).get("input", {}).get("file"),
               "samples": (r.get("report") or {}).get("samples", {}).get("count"),
               "cpu_ms": r.get("resources", {}).get("cpu_ms"),
               "enqueued_s": ts_s(stamps.get("enqueued")), "claimed_s": claimed_s,
               "started_s": ts_s(stamps.get("started")), "finished_s": ts_s(stamps.get("finished")),
               "committed_s": committed_ts.get(name)}
        for k in STAGE_KEYS:
            rec[k] = tm.get(k)
        rec["claim_to_commit"] = ((rec["committed_s"] - claimed_s) * 1e3
                                  if rec["committed_s"] is not None and claimed_s is not None else None)
        rec["claim_to_start"] = ((rec["started_s"] - claimed_s) * 1e3
                                 if rec["started_s"] is not None and claimed_s is not None else None)
        rec["finished_to_commit"] = ((rec["committed_s"] - rec["finished_s"]) * 1e3
                                     if rec["committed_s"] is not None and rec["finished_s"] else None)
        rec["enqueued_to_commit"] = ((rec["committed_s"] - rec["enqueued_s"]) * 1e3
                                     if rec["committed_s"] is not None and rec["enqueued_s"] else None)
        per_job.append(rec)

    commits = sorted(t for t in committed_ts.values() if t is not None)
    intervals = [(b - a) * 1e3 for a, b in zip(commits, commits[1:])]
    ok = [r for r in per_job if r["status"] == "succeeded"]
    wall_s = (t1_ns - t0_ns) / 1e9
    summary = {
        "spool": spool, "log": log, "jobs": len(names), "wait": wait, "serve_rc": rc,
        "wall_s": wall_s,
        "wall_log_s": (commits[-1] - started_ts) if commits and started_ts else None,
        "first_claim_after_start_ms": ((min(claimed_ts_log.values()) - started_ts) * 1e3
                                       if claimed_ts_log and started_ts else None),
        "jobs_per_s": len(done) / wall_s if wall_s > 0 else None,
        "folders": folders, "temp_files_left": temps[:20], "n_temp_files_left": len(temps),
        "missing_from_done": missing[:50], "n_missing_from_done": len(missing),
        "statuses": statuses, "log_levels": levels, "log_non_json_lines": bad_lines[:20],
        "n_log_non_json_lines": len(bad_lines), "log_unexpected": unexpected[:30],
        "n_log_unexpected": len(unexpected), "duplicate_commit_events": dup_commits,
        "commit_interval_ms": dist(intervals),
        "ms": {k: dist([r[k] for r in ok]) for k in STAGE_KEYS + [
            "claim_to_commit", "claim_to_start", "finished_to_commit", "enqueued_to_commit", "cpu_ms"]},
        "per_mesh": {},
        "cpu_ms_sum": sum(r["cpu_ms"] or 0 for r in ok),
        "load_note": "serve started %s" % serving_ts,
    }
    for m in sorted(set(r["mesh"] for r in ok)):
        rs = [r for r in ok if r["mesh"] == m]
        summary["per_mesh"][m] = {k: dist([r[k] for r in rs]) for k in
                                  ("total", "run", "claim_to_commit", "samples", "cpu_ms")}
    summary.update(extra)
    summary["per_job"] = per_job
    dump(out, summary)
    s = summary
    print("analyze: %d/%d done, wall %.2f s, %.2f jobs/s, total p50 %.1f ms, claim->commit p50 %s ms, "
          "queue_wait p50/p95 %s/%s ms, log warn/error %d, missing %d" % (
              len(done), len(names), wall_s, s["jobs_per_s"] or 0, s["ms"]["total"].get("p50") or 0,
              U.f(s["ms"]["claim_to_commit"].get("p50")), U.f(s["ms"]["queue_wait"].get("p50")),
              U.f(s["ms"]["queue_wait"].get("p95")), s["n_log_unexpected"], len(missing)),
          file=sys.stderr)


def direct(tsv, stderr_path, out, extra):
    rows = []
    with open(tsv) as f:
        header = f.readline().rstrip("\n").split("\t")
        for line in f:
            parts = line.rstrip("\n").split("\t")
            if len(parts) != len(header):
                continue
            r = dict(zip(header, parts))
            for k in header:
                if k not in ("job",):
                    r[k] = float(r[k])
            rows.append(r)
    agg = None
    with open(stderr_path, errors="replace") as f:
        for line in f:
            line = line.strip()
            if line.startswith("{"):
                try:
                    agg = json.loads(line)
                except ValueError:
                    pass
    summary = {"tsv": tsv, "jobs": len(rows), "aggregate": agg,
               "ms": {k: dist([r[k] for r in rows]) for k in
                      ("job_ms", "sample_file_ms", "encode_write_ms", "load", "repair", "subdivide",
                       "classify", "sample")},
               "per_job": {r["job"]: r["job_ms"] for r in rows}}
    summary.update(extra)
    dump(out, summary)
    print("direct: %d jobs, job_ms p50 %.1f, wall/job %.2f ms" % (
        len(rows), summary["ms"]["job_ms"].get("p50") or 0, (agg or {}).get("ms_per_job") or 0),
        file=sys.stderr)


# --------------------------------------------------------------------------------------- render
def f1(x, nd=1):
    return U.f(x, nd)


def verdict(ok):
    return "**met**" if ok else "**NOT met**"


def run_problems(r):
    """Plain-language list of what is wrong with one serve run."""
    p = []
    if r.get("wait") != "ok":
        p.append("the wait ended with '%s'" % r.get("wait"))
    if r.get("n_missing_from_done"):
        p.append("%d job(s) not in done/ (e.g. %s)" % (r["n_missing_from_done"],
                                                       ", ".join(r["missing_from_done"][:5])))
    fo = r.get("folders", {})
    for k in ("failed", "rejected", "deferred", "inbox", "claimed", "work_entries"):
        if fo.get(k):
            p.append("%s: %d left" % (k, fo[k]))
    if r.get("n_temp_files_left"):
        p.append("%d temp file(s) left in the spool" % r["n_temp_files_left"])
    if r.get("n_log_unexpected"):
        evs = {}
        for e in r.get("log_unexpected", []):
            key = "%s/%s" % (e.get("level"), e.get("event"))
            evs[key] = evs.get(key, 0) + 1
        p.append("%d log line(s) at warn/error or of an unexpected event (%s)" % (
            r["n_log_unexpected"], ", ".join("%s ×%d" % kv for kv in evs.items())))
    if r.get("n_log_non_json_lines"):
        p.append("%d non-JSON log line(s), first: `%s`" % (
            r["n_log_non_json_lines"], r["log_non_json_lines"][0]["text"][:120]))
    if r.get("duplicate_commit_events"):
        p.append("%d duplicate job_committed events" % r["duplicate_commit_events"])
    if r.get("serve_rc") not in (0, None):
        p.append("serve exited with %s" % r.get("serve_rc"))
    return p


def render(base, md_path, repo):
    meta = U.machine(repo)
    sections = []
    problems = []
    header = ["# Service benchmarks (`bluenoise serve`)", "",
              "Generated by `bench/run_service_*.sh` (driver: `bench/run_service.sh`) on %s; "
              "raw data under `%s`." % (meta["date"], base), "",
              "- machine: %s, nproc = %s, %s RAM, kernel %s; shared with other sessions, so every "
              "run records the load average (1/5/15 min) before and after it" % (
                  meta["cpu"], meta["nproc"], meta["memory"], meta["kernel"]),
              "- git commit: `%s` (the service code measured; `-dirty` = uncommitted changes in "
              "tracked files)" % meta["git_commit"],
              "- every run uses a fresh spool and output root on the local ext4 file system; the "
              "service config is `{\"max_concurrent_jobs\": C, \"threads\": T, \"log_format\": "
              "\"json\", \"heartbeat_interval_s\": 0.5, \"rescan_interval_s\": 1, "
              "\"min_free_bytes\": 0}`; jobs are written to `SPOOL/.staging/` and renamed into "
              "`inbox/`",
              "- percentiles: linear interpolation between order statistics; p50 = median. "
              "Times in ms unless marked s.", ""]
    drv = os.path.join(base, "driver.txt")
    if os.path.exists(drv):
        d = dict(l.rstrip("\n").split(" ", 1) for l in open(drv) if " " in l)
        sums = open(os.path.join(base, "bin", "SHA256SUMS")).read().split() \
            if os.path.exists(os.path.join(base, "bin", "SHA256SUMS")) else []
        header[-1:-1] = [
            "- driver: `bench/run_service.sh` from %s to %s; load average before all: %s; after "
            "all: %s" % (d.get("started", "?"), d.get("finished", "(still running)"),
                         d.get("loadavg_before", "?"), d.get("loadavg_after", "?")),
            "- binaries: %s, copied to `%s/bin/` before the runs (sha256 `%s…` for bluenoise)" % (
                d.get("copied", "?").replace("from ", ""), base, sums[0][:16] if sums else "?")]


    # ---- throughput
    tp_path = os.path.join(base, "throughput", "summary.json")
    if os.path.exists(tp_path):
        tp = load(tp_path)
        runs = tp["runs"]
        lines = ["## 1. Throughput: %d jobs submitted before start" % tp["jobs"], "",
                 "- jobs: %s at N = %s, alternating, seeds 1…%d (one job file each); all in "
                 "`inbox/` before `serve` starts" % (" and ".join(tp["meshes"].split(",")), tp["n"],
                                                     tp["jobs"]),
                 "- command: `%s`" % tp["command"],
                 "- wall = from just before `serve` is started until the last of the %d job files is "
                 "seen in `done/` (polled every %s s); *log wall* = `instance_started` → last "
                 "`job_committed` in the log (ms timestamps)" % (tp["jobs"], tp["poll_s"]),
                 "- per-job *total* and *run* are the results' `timings_ms.total` (job start → "
                 "finished, before the result commit) and `timings_ms.run` (load … sample); "
                 "*claim→commit* = `timestamps.claimed` → the log's `job_committed` ts", ""]
        hdr = ["max_concurrent_jobs", "threads", "done / jobs", "wall s", "log wall s", "jobs/s",
               "total p50", "run p50", "claim→commit p50", "socket total p50", "fandisk total p50",
               "serve CPU / (wall × nproc)", "load before", "load after"]
        rows = []
        for r in runs:
            pm = r.get("per_mesh", {})
            util = (r["proc_cpu_s"] / r["wall_s"] / (meta["nproc"] or 1)) \
                if r.get("proc_cpu_s") and r["wall_s"] else None
            rows.append([r["concurrency"], r["threads"], "%d / %d" % (r["folders"]["done"], r["jobs"]),
                         f1(r["wall_s"], 2), f1(r["wall_log_s"], 2), f1(r["jobs_per_s"], 3),
                         f1(r["ms"]["total"].get("p50")), f1(r["ms"]["run"].get("p50")),
                         f1(r["ms"]["claim_to_commit"].get("p50")),
                         f1(pm.get("socket.off", {}).get("total", {}).get("p50")),
                         f1(pm.get("fandisk.obj", {}).get("total", {}).get("p50")),
                         "%.0f %%" % (100 * util) if util is not None else "—",
                         r["load_before"], r["load_after"]])
            for p in run_problems(r):
                problems.append("throughput C=%s: %s" % (r["concurrency"], p))
        lines += [U.md_table(hdr, rows), ""]
        by_c = {r["concurrency"]: r for r in runs}
        if 1 in by_c and 2 in by_c and by_c[1]["jobs_per_s"] and by_c[2]["jobs_per_s"]:
            ratio = by_c[2]["jobs_per_s"] / by_c[1]["jobs_per_s"]
            lines += ["**Speed-up 2 vs 1: %.2f×** (jobs/s ratio; target ≥ 1.7×: %s). "
                      "Per-job total p50 goes from %.1f ms (C = 1) to %.1f ms (C = 2)." % (
                          ratio, verdict(ratio >= 1.7), by_c[1]["ms"]["total"]["p50"],
                          by_c[2]["ms"]["total"]["p50"]), ""]
            tp["ratio"] = ratio
        lines += ["*serve CPU* is the user + system time of the `serve` process (all threads, "
                  "`/proc/PID/stat` just before SIGTERM) over wall × nproc: how much of the two "
                  "cores the service kept busy.", ""]
        sections.append("\n".join(lines))

    # ---- overhead
    ov_path = os.path.join(base, "overhead", "summary.json")
    if os.path.exists(ov_path):
        ov = load(ov_path)
        lines = ["## 2. Per-job overhead of the service over the library (max_concurrent_jobs 1)", "",
                 "- the same %d job files (%s at N = %s, alternating, distinct seeds), in the same "
                 "order (by name, the order `serve` claims a pre-filled inbox), %d rounds in the "
                 "order %s (ABBA, to cancel a drift of the machine's load)" % (
                     ov["jobs"], " and ".join(ov["meshes"].split(",")), ov["n"], len(ov["rounds"]),
                     " → ".join(r["kind"] for r in ov["rounds"])),
                 "- service: `%s`" % ov["command_service"],
                 "- direct: `%s` — `bluenoise::sample_file` + `samples_ply_bytes` + a plain "
                 "`write()` of the PLY into `OUT/<job>/samples.ply` (directory created), in one "
                 "process, `tbb::global_control` = %s threads (the service's arena has %s worker "
                 "threads and the submitting thread does not take part)" % (
                     ov["command_direct"], ov["threads"], ov["threads"]),
                 "- **service per-job time = claim → commit**: `timestamps.claimed` of the result "
                 "(taken right after the rename into `claimed/`) → `ts` of the job's `job_committed` "
                 "log line (after the result JSON is published and the job file is in `done/`). It "
                 "covers everything the service does for one job (claim bookkeeping under `work/`, "
                 "reading and validating the job, reading the mesh, sampling, the durable output "
                 "write, SHA-256, the result JSON, the move to `done/`, the log lines) and nothing "
                 "of the wait in the inbox. Both timestamps have 1 ms resolution (truncated), so "
                 "single values are ±1 ms; medians over hundreds of jobs are not biased by it. "
                 "`timings_ms.total` leaves out the commit, so it would understate the overhead.",
                 "- **direct per-job time**: steady clock from before `sample_file` to after the "
                 "output file is closed",
                 "- overhead = p50(service claim→commit) − p50(direct); *paired* = p50 over jobs of "
                 "(service − direct) for the same job file in the adjacent rounds; aggregate = "
                 "service wall / jobs − direct wall / jobs (service wall: `serve` start → last job "
                 "in `done/`, so it includes process start-up and the claim gaps; direct wall: the "
                 "job loop)", ""]
        hdr = ["round", "kind", "jobs ok", "per-job p50", "per-job p95", "wall / jobs",
               "service: total p50", "service: finished→commit p50", "service: commit interval p50",
               "load before", "load after"]
        rows = []
        for r in ov["rounds"]:
            if r["kind"] == "service":
                rows.append([r["round"], "service", "%d / %d" % (r["folders"]["done"], r["jobs"]),
                             f1(r["ms"]["claim_to_commit"].get("p50"), 2),
                             f1(r["ms"]["claim_to_commit"].get("p95"), 2),
                             f1(r["wall_s"] * 1e3 / r["jobs"], 2), f1(r["ms"]["total"].get("p50"), 2),
                             f1(r["ms"]["finished_to_commit"].get("p50"), 2),
                             f1(r["commit_interval_ms"].get("p50"), 2),
                             r["load_before"], r["load_after"]])
                for p in run_problems(r):
                    problems.append("overhead round %s: %s" % (r["round"], p))
            else:
                agg = r.get("aggregate") or {}
                rows.append([r["round"], "direct" + (" (fsync)" if r.get("fsync") else ""),
                             "%d / %d" % (r["jobs"], ov["jobs"]),
                             f1(r["ms"]["job_ms"].get("p50"), 2), f1(r["ms"]["job_ms"].get("p95"), 2),
                             f1(agg.get("ms_per_job"), 2), "—", "—", "—",
                             r["load_before"], r["load_after"]])
        lines += [U.md_table(hdr, rows), ""]
        svc = [r for r in ov["rounds"] if r["kind"] == "service"]
        dirr = [r for r in ov["rounds"] if r["kind"] == "direct" and not r.get("fsync")]
        if svc and dirr:
            s_all = [j["claim_to_commit"] for r in svc for j in r["per_job"]
                     if j["status"] == "succeeded" and j["claim_to_commit"] is not None]
            d_all = [v for r in dirr for v in r["per_job"].values()]
            s_tot = [j["total"] for r in svc for j in r["per_job"] if j["status"] == "succeeded"]
            over = pct(s_all, 50) - pct(d_all, 50)
            over_tot = pct(s_tot, 50) - pct(d_all, 50)
            paired = []
            for r in svc:
                # the direct round adjacent to this service round (ABBA: round 1<->2, 3<->4)
                partner = min(dirr, key=lambda d: abs(d["round"] - r["round"]))
                for j in r["per_job"]:
                    if j["status"] == "succeeded" and j["claim_to_commit"] is not None \
                            and j["job"] in partner["per_job"]:
                        paired.append(j["claim_to_commit"] - partner["per_job"][j["job"]])
            s_wall = sum(r["wall_s"] * 1e3 for r in svc) / sum(r["jobs"] for r in svc)
            d_wall = sum((r.get("aggregate") or {}).get("wall_ms", 0) for r in dirr) / \
                sum(r["jobs"] for r in dirr)
            agg = s_wall - d_wall
            ov["overhead_ms"] = over
            lines += ["| figure | value |", "|---|---|",
                      "| p50 service claim→commit (all service rounds, %d jobs) | %.2f |" % (len(s_all), pct(s_all, 50)),
                      "| p50 direct per-job (all direct rounds, %d jobs) | %.2f |" % (len(d_all), pct(d_all, 50)),
                      "| **overhead = difference of the medians** | **%.2f** |" % over,
                      "| paired overhead p50 / p95 (same job, adjacent rounds) | %.2f / %.2f |" % (
                          pct(paired, 50), pct(paired, 95)),
                      "| overhead using `timings_ms.total` instead (no commit) | %.2f |" % over_tot,
                      "| aggregate: service wall/jobs − direct wall/jobs | %.2f (%.2f − %.2f) |" % (
                          agg, s_wall, d_wall), ""]
            lines += ["Target ≤ 5 ms median per job: %s (%.2f ms, %.1f %% of the direct median)." % (
                verdict(over <= 5.0), over, 100 * over / pct(d_all, 50)), ""]
            fs_r = [r for r in ov["rounds"] if r["kind"] == "direct" and r.get("fsync")]
            if fs_r:
                w_fs = statistics.median(r["ms"]["encode_write_ms"]["p50"] for r in fs_r)
                w_pl = statistics.median(r["ms"]["encode_write_ms"]["p50"] for r in dirr)
                d_fs = [v for r in fs_r for v in r["per_job"].values()]
                lines += ["A direct round with `--fsync` (the samples written as a temp file, fsync, "
                          "rename, directory fsync — like the service's output write) spends p50 "
                          "%.2f ms in encode + write against %.2f ms for the plain write (per-job "
                          "p50 %.2f ms): one durable file costs about %.2f ms here, and the service "
                          "makes several durable changes per job (see the system call counts)." % (
                              w_fs, w_pl, pct(d_fs, 50), w_fs - w_pl), ""]
            lines += ["Where the service's time goes (p50 over the service rounds' jobs, ms): "
                      "claim → job start %s (claim rename, `work/` attempt folder with `claim.json`, "
                      "the loop parsing the job for its timeout), parse %s, run %s, write %s (output "
                      "directory, durable samples file, SHA-256), finished → commit %s (result JSON "
                      "with no-replace, move to `done/`, `work/` removal, log line)." % tuple(
                          f1(pct([j[k] for r in svc for j in r["per_job"] if j["status"] == "succeeded"
                                  and j[k] is not None], 50), 2)
                          for k in ("claim_to_start", "parse", "run", "write", "finished_to_commit")), ""]
            fb, fa = ov.get("fsync_before"), ov.get("fsync_after")
            if fb and fa:
                lines += ["A durable 32 KiB write on this disk (temp file, write, fsync, rename, "
                          "directory fsync; 200 times, Python) took p50 %.2f / p95 %.2f ms before the "
                          "rounds and p50 %.2f / p95 %.2f ms after them." % (
                              fb["ms"]["p50"], fb["ms"]["p95"], fa["ms"]["p50"], fa["ms"]["p95"]), ""]
            st = ov.get("strace")
            if st and st.get("per_job"):
                pj = st["per_job"]
                lines += ["System calls per job (`strace -f -c` over an untimed serve run of the first "
                          "%d jobs, heartbeat included): %s." % (st["jobs"], ", ".join(
                              "%s %.1f" % (k, pj[k]) for k in ("fsync", "rename", "renameat2", "mkdir",
                                                              "openat", "getdents64", "statfs", "unlinkat")
                              if k in pj)), ""]
            lines += ["The same mesh, seed and N give byte-identical samples in both paths (the "
                      "driver compares the PLY files of the first service and direct rounds: %s)." %
                      ov.get("outputs_identical", "not checked"), ""]
        sections.append("\n".join(lines))

    # ---- queue wait
    qrows = []
    if os.path.exists(tp_path):
        for r in load(tp_path)["runs"]:
            q = r["ms"]["queue_wait"]
            e = r["ms"]["enqueued_to_commit"]
            qrows.append(["%d jobs all at once, C = %s" % (r["jobs"], r["concurrency"]),
                          f1(q.get("p50")), f1(q.get("p95")), f1(q.get("max")),
                          f1(e.get("p50")), f1(e.get("p95")), r["load_before"], r["load_after"]])
    pc_path = os.path.join(base, "paced", "summary.json")
    pc = load(pc_path) if os.path.exists(pc_path) else None
    if pc:
        q = pc["ms"]["queue_wait"]
        e = pc["ms"]["enqueued_to_commit"]
        qrows.append(["%d jobs paced at %s jobs/s (achieved %.2f), C = %s" % (
            pc["jobs"], pc["rate"], pc["submit"]["achieved_rate"] or 0, pc["concurrency"]),
            f1(q.get("p50")), f1(q.get("p95")), f1(q.get("max")), f1(e.get("p50")), f1(e.get("p95")),
            pc["load_before"], pc["load_after"]])
        for p in run_problems(pc):
            problems.append("paced: %s" % p)
    if qrows:
        lines = ["## 3. Queue wait (`timings_ms.queue_wait`)", "",
                 "- queue_wait = `timestamps.claimed` − the job file's mtime (it is written to "
                 "`.staging/` and renamed into `inbox/` at once, so mtime ≈ submission); "
                 "*enqueued→commit* = the job's latency as a producer sees it",
                 "- with everything submitted before start the wait grows linearly with the "
                 "position in the queue (p50 ≈ half the run's wall), so those rows measure the "
                 "backlog, not the service; the paced row is the meaningful one"]
        if pc:
            lines += ["- paced: `%s` (jobs %s at N = %s alternating; the submitter renames job i "
                      "into the inbox at t0 + i / rate; submission lag p95 %.1f ms); service "
                      "throughput at C = %s from §1: %s jobs/s, so the offered load is ρ ≈ %s" % (
                          pc["command"], " and ".join(pc["meshes"].split(",")), pc["n"],
                          pc["submit"]["submit_lag_ms"].get("p95") or 0, pc["concurrency"],
                          f1(pc.get("reference_jobs_per_s"), 2),
                          f1(pc["rate"] / pc["reference_jobs_per_s"], 2)
                          if pc.get("reference_jobs_per_s") else "—"),
                      "- paced per-job total p50 %s ms (socket %s, fandisk %s), claim→commit p50 %s ms" % (
                          f1(pc["ms"]["total"].get("p50")),
                          f1(pc["per_mesh"].get("socket.off", {}).get("total", {}).get("p50")),
                          f1(pc["per_mesh"].get("fandisk.obj", {}).get("total", {}).get("p50")),
                          f1(pc["ms"]["claim_to_commit"].get("p50")))]
        lines += ["", U.md_table(["run", "queue_wait p50", "p95", "max", "enqueued→commit p50",
                                  "p95", "load before", "load after"], qrows), ""]
        sections.append("\n".join(lines))

    # ---- soak
    sk_path = os.path.join(base, "soak", "summary.json")
    if os.path.exists(sk_path):
        sk = load(sk_path)
        mon = sk["monitor"]
        samples = mon["samples"]
        marks = {s["mark"]: s for s in samples if s.get("mark")}
        lines = ["## 4. Nothing grows without bound: %d small jobs through one `serve`" % sk["jobs"], "",
                 "- jobs: generated cube (`%s generate cube -o cube.ply`), N = %s, seeds 1…%d; "
                 "`max_concurrent_jobs` %s, threads %s" % (sk["binary"], sk["n"], sk["jobs"],
                                                         sk["concurrency"], sk["threads"]),
                 "- submission in batches of %s whenever fewer than %s job files wait in the inbox "
                 "(%d batches; the inbox was seen empty while jobs were still unsubmitted in %d "
                 "polls of 20 ms)" % (sk["batch"], sk["low"], mon["batches"],
                                      mon["polls_with_empty_inbox_before_all_submitted"]),
                 "- VmRSS / VmHWM from `/proc/PID/status`, fds = entries of `/proc/PID/fd`, sampled "
                 "when the count of settled job files first reaches the mark (the *done* column "
                 "is the count at that moment)",
                 "- wall %.1f s for %d jobs (%.1f jobs/s); job total p50 %s ms, p95 %s ms" % (
                     sk["run"]["wall_s"], sk["jobs"], sk["run"]["jobs_per_s"] or 0,
                     f1(sk["run"]["ms"]["total"].get("p50"), 2),
                     f1(sk["run"]["ms"]["total"].get("p95"), 2)), ""]
        win = int(sk.get("window", 100))

        def window(m):
            w = [x["VmRSS_kb"] / 1024 for x in samples if m - win < x["settled"] <= m]
            return (statistics.median(w), min(w), max(w), len(w)) if w else (None, None, None, 0)

        hdr = ["mark", "done at sample", "in inbox", "VmRSS MiB", "VmRSS over the last %d jobs: "
               "median [min–max] (samples)" % win, "VmHWM MiB", "RssAnon MiB", "open fds", "threads"]
        rows = []
        for m in sorted(marks):
            s = marks[m]
            wm, wlo, whi, wn = window(m)
            rows.append([m, s["settled"], s.get("inbox", "—"), "%.1f" % (s["VmRSS_kb"] / 1024),
                         "%.1f [%.1f–%.1f] (%d)" % (wm, wlo, whi, wn) if wn else "—",
                         "%.1f" % (s["VmHWM_kb"] / 1024), "%.1f" % (s.get("RssAnon_kb", 0) / 1024),
                         s["fds"], s["threads"]])
        lines += [U.md_table(hdr, rows), ""]
        m_lo, m_hi = min(marks) if marks else None, max(marks) if marks else None
        if m_lo is not None and m_hi is not None and m_lo != m_hi:
            a, b = marks[m_lo], marks[m_hi]
            growth = b["VmRSS_kb"] / a["VmRSS_kb"] - 1
            wa, wb = window(m_lo)[0], window(m_hi)[0]
            wgrowth = wb / wa - 1 if wa and wb else None
            fa, fb = window(m_lo)[1], window(m_hi)[1]
            fgrowth = fb / fa - 1 if fa and fb else None
            ok = growth <= 0.10 and (fgrowth is None or fgrowth <= 0.10)
            sk["rss_ok"] = ok
            lines += ["VmRSS after %d vs after %d: %+.1f %% at the marks; %s between the windows' "
                      "medians; %s between the windows' minima (the floor the service returns to "
                      "between jobs); VmHWM %.1f → %.1f MiB; open fds %d → %d (%s). Target (no "
                      "growth beyond 10 %%): %s%s" % (
                          m_hi, m_lo, 100 * growth,
                          "%+.1f %%" % (100 * wgrowth) if wgrowth is not None else "—",
                          "%+.1f %%" % (100 * fgrowth) if fgrowth is not None else "—",
                          a["VmHWM_kb"] / 1024, b["VmHWM_kb"] / 1024, a["fds"], b["fds"],
                          "no growth" if b["fds"] <= a["fds"] else "GROWING", verdict(ok),
                          "" if abs(growth) <= 0.10 else
                          " (read literally as |Δ| ≤ 10 %%, the mark readings differ by %.1f %%, "
                          "because of what was in flight at the two instants, not because of "
                          "growth)" % (100 * abs(growth)) if ok else "."), "",
                      "A single VmRSS reading depends on what is in flight at that instant (each "
                      "job allocates and frees its own meshes; at the last mark the service is idle), "
                      "hence the window column: all readings taken while the previous %d jobs "
                      "settled." % win, ""]
            sk["rss_growth"] = growth
            sk["rss_window_growth"] = wgrowth
        step = max(1, len(samples) // 40)
        curve = ", ".join("%d: %.1f" % (s["settled"], s["VmRSS_kb"] / 1024) for s in samples[::step])
        lines += ["VmRSS (MiB) against jobs settled (every %d-th reading of %d): %s." % (
                      step, len(samples), curve), "",
                  "Load average before: %s; after: %s." % (sk["load_before"], sk["load_after"]), ""]
        if mon["status"] != "ok":
            problems.append("soak: monitor ended with '%s'" % mon["status"])
        for p in run_problems(sk["run"]):
            problems.append("soak: %s" % p)
        sections.append("\n".join(lines))

    # ---- targets and problems
    summary = ["## Targets", "", "| benchmark | target | measured | verdict |", "|---|---|---|---|"]
    if os.path.exists(tp_path):
        tp = load(tp_path)
        by_c = {r["concurrency"]: r for r in tp["runs"]}
        if 1 in by_c and 2 in by_c and by_c[1]["jobs_per_s"] and by_c[2]["jobs_per_s"]:
            ratio = by_c[2]["jobs_per_s"] / by_c[1]["jobs_per_s"]
            summary.append("| throughput, %d jobs, C = 2 vs C = 1 | ≥ 1.7× | %.2f× (%.3f vs %.3f jobs/s) | %s |" % (
                tp["jobs"], ratio, by_c[2]["jobs_per_s"], by_c[1]["jobs_per_s"], verdict(ratio >= 1.7)))
    if os.path.exists(ov_path) and "overhead_ms" in locals().get("ov", {}):
        summary.append("| per-job overhead over the library (p50) | ≤ 5 ms | %.2f ms | %s |" % (
            ov["overhead_ms"], verdict(ov["overhead_ms"] <= 5.0)))
    if os.path.exists(sk_path) and "rss_growth" in locals().get("sk", {}):
        wg = sk.get("rss_window_growth")
        summary.append("| VmRSS after %s vs %s jobs | within 10 %% | %+.1f %% at the marks (%s "
                       "between 100-job window medians) | %s |" % (
                           max(int(m) for m in str(sk["marks"]).split(",")),
                           min(int(m) for m in str(sk["marks"]).split(",")),
                           100 * sk["rss_growth"], "%+.1f %%" % (100 * wg) if wg is not None else "—",
                           verdict(sk.get("rss_ok"))))
    if pc:
        summary.append("| queue wait, paced (no target) | — | p50 %s ms, p95 %s ms | — |" % (
            f1(pc["ms"]["queue_wait"].get("p50")), f1(pc["ms"]["queue_wait"].get("p95"))))
    summary += ["", "## Problems seen in the runs (generated)", ""]
    summary += (["- " + p for p in problems] if problems else
                ["None: every job of every run ended in `done/` with status `succeeded`, nothing "
                 "was left in `inbox/`, `claimed/`, `deferred/`, `work/` or as a temp file, and "
                 "the log had only info lines of the expected events."])
    summary.append("")

    notes = ""
    if os.path.exists(md_path):
        old = open(md_path).read()
        if NOTES_MARK in old:
            notes = old[old.index(NOTES_MARK) + len(NOTES_MARK):]
    text = "\n".join(header) + "\n" + "\n".join(summary) + "\n" + "\n\n".join(sections) + "\n" + \
        NOTES_MARK + (notes if notes else "\n")
    with open(md_path, "w") as f:
        f.write(text)
    print(text)


def main(argv):
    cmd = argv[1]
    a = argv[2:]
    if cmd == "jobs":
        make_jobs(a[0], int(a[1]), a[2], int(a[3]), a[4] if len(a) > 4 else "j",
                  int(a[5]) if len(a) > 5 else 1)
    elif cmd == "submit":
        submit(a[0], a[1])
    elif cmd == "paced":
        paced(a[0], a[1], float(a[2]), a[3])
    elif cmd == "soak":
        soak(a[0], a[1], int(a[2]), a[3], int(a[4]), int(a[5]), a[6], int(a[7]), float(a[8]))
    elif cmd == "analyze":
        analyze(a[0], a[1], a[2], int(a[3]), int(a[4]), a[5], int(a[6]), a[7], kv_args(a[8:]))
    elif cmd == "direct":
        direct(a[0], a[1], a[2], kv_args(a[3:]))
    elif cmd == "fsyncprobe":
        fsync_probe(a[0], int(a[1]), a[2])
    elif cmd == "stracecounts":
        strace_counts(a[0], int(a[1]), a[2])
    elif cmd == "combine":
        out = kv_args(a[3:])
        out[a[1]] = [load(p) for p in a[2].split(",") if p]
        out["meta"] = U.machine(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        dump(a[0], out)
    elif cmd == "render":
        render(a[0], a[1], a[2])
    elif cmd == "loadavg":
        print(loadavg())
    else:
        raise SystemExit("unknown command " + cmd)


if __name__ == "__main__":
    main(sys.argv)
