#!/usr/bin/python3
"""Mutation check of issue 13: does a 1 % error in a model coefficient fail a test?

Copies the tree (git archive of a revision, or the working tree), configures ONE build directory
in the copy with ccache, builds it once and runs the suite once (baseline), then per mutant of
mutants.py: applies the patch, rebuilds incrementally, runs the unit tests (ctest -LE
integration) and, only if none of them failed, the integration tests (ctest -L integration);
records the failing tests, reverts the patch. Writes a markdown table and a JSON file.

Not part of CI (it rebuilds once per mutant). See tests/mutation/README.md.

  /usr/bin/python3 tests/mutation/run_mutants.py --out /tmp/report.md            # all, HEAD
  /usr/bin/python3 tests/mutation/run_mutants.py --only k_from_E,node_mass --working-tree
  /usr/bin/python3 tests/mutation/run_mutants.py --check      # only verify the snippets
"""
import argparse
import datetime
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import mutants as mutant_list  # noqa: E402

REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
TREE_LABEL = ".mutation_tree"  # in the copy: what it was copied from


class MutantError(Exception):
    """A mutant whose snippet does not occur exactly once (the list has rotted)."""


def log(message):
    stamp = datetime.datetime.now().strftime("%H:%M:%S")
    print(f"[{stamp}] {message}", flush=True)


def check_edits(root, mutant):
    """Raises MutantError unless every snippet of `mutant` occurs exactly once."""
    for e in mutant["edits"]:
        path = os.path.join(root, e["file"])
        if not os.path.isfile(path):
            raise MutantError(f"mutant {mutant['id']}: file {e['file']} does not exist")
        with open(path, encoding="utf-8") as f:
            count = f.read().count(e["snippet"])
        if count != 1:
            raise MutantError(
                f"mutant {mutant['id']}: the snippet occurs {count} times in {e['file']} "
                f"(must be exactly once; update tests/mutation/mutants.py):\n  {e['snippet']!r}")
        if e["snippet"] == e["replacement"]:
            raise MutantError(f"mutant {mutant['id']}: replacement equals the snippet")


def apply_mutant(root, mutant):
    """Applies the edits; returns {path: original text} for revert_mutant()."""
    check_edits(root, mutant)
    originals = {}
    for e in mutant["edits"]:
        path = os.path.join(root, e["file"])
        if path not in originals:
            with open(path, encoding="utf-8") as f:
                originals[path] = f.read()
    for e in mutant["edits"]:
        path = os.path.join(root, e["file"])
        with open(path, encoding="utf-8") as f:
            text = f.read()
        if text.count(e["snippet"]) != 1:  # two edits of one mutant overlapping
            raise MutantError(f"mutant {mutant['id']}: edits overlap in {e['file']}")
        with open(path, "w", encoding="utf-8") as f:
            f.write(text.replace(e["snippet"], e["replacement"]))
    return originals


def revert_mutant(originals):
    for path, text in originals.items():
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)


def copy_tree(args, src):
    """Fills `src` with the tree to mutate."""
    if args.working_tree:
        ignore = shutil.ignore_patterns(".git", "build", "__pycache__", "runs")
        shutil.copytree(REPO, src, ignore=ignore, symlinks=True)
        label = f"working tree of {REPO}"
        log(f"copied the {label} to {src}")
    else:
        os.makedirs(src)
        archive = subprocess.run(["git", "-C", REPO, "archive", "--format=tar", args.rev],
                                 check=True, stdout=subprocess.PIPE).stdout
        subprocess.run(["tar", "-x", "-C", src], input=archive, check=True)
        rev = subprocess.run(["git", "-C", REPO, "rev-parse", args.rev], check=True,
                             stdout=subprocess.PIPE, text=True).stdout.strip()
        label = f"{args.rev} = {rev[:10]}"
        log(f"git archive of {label} into {src}")
    with open(os.path.join(src, TREE_LABEL), "w", encoding="utf-8") as f:
        f.write(label)


def tree_label(src):
    path = os.path.join(src, TREE_LABEL)
    if not os.path.isfile(path):
        return "unknown (reused copy without " + TREE_LABEL + ")"
    with open(path, encoding="utf-8") as f:
        return f.read().strip()


def environment(workdir):
    env = dict(os.environ)
    # ccache: paths below the copy's parent are hashed relative to the build directory, so the
    # copy hits the cache of any other checkout with the same layout (src/, src/build/).
    env["CCACHE_BASEDIR"] = workdir
    env["CCACHE_NOHASHDIR"] = "1"
    env.setdefault("OMP_NUM_THREADS", "2")
    env["OMP_WAIT_POLICY"] = "passive"
    return env


def run(cmd, env, timeout=None):
    """Runs cmd; returns (exit code, combined output, seconds)."""
    start = time.monotonic()
    try:
        p = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True, errors="replace", timeout=timeout)
        return p.returncode, p.stdout, time.monotonic() - start
    except subprocess.TimeoutExpired as e:
        out = e.stdout.decode(errors="replace") if isinstance(e.stdout, bytes) else (e.stdout or "")
        return -1, out + f"\n[timed out after {timeout} s]", time.monotonic() - start


def build(build_dir, jobs, env):
    code, out, seconds = run(["cmake", "--build", build_dir, "-j", str(jobs)], env)
    return code == 0, out, seconds


def failure_excerpt(output, limit=8, width=400):
    """The lines of each failure in a ctest log: GoogleTest's 'file:line: Failure' block (the
    assertion, the values, the tolerance), a Python traceback's last lines, ctest's timeouts."""
    lines = output.splitlines()
    out = []
    for k, line in enumerate(lines):
        text = line.strip()
        if text.endswith(": Failure"):
            block = [text]
            for follow in lines[k + 1:k + 9]:
                f = follow.strip()
                if not f or f.startswith("[") or f.endswith(": Failure"):
                    break
                block.append(f)
            out.append(" ".join(block)[:width])
        elif re.match(r"(AssertionError|[A-Za-z.]*Error:|FAIL:)", text) or "***Timeout" in text:
            out.append(text[:width])
        if len(out) >= limit:
            break
    return out


def ctest(build_dir, label_args, timeout, env, log_path, keep_failed=False):
    """Runs ctest -j1; returns (failed test names, excerpt of the failure output, seconds).
    keep_failed: leave ctest's list of the last failures in place (for --rerun-failed)."""
    failed_log = os.path.join(build_dir, "Testing", "Temporary", "LastTestsFailed.log")
    if os.path.exists(failed_log) and not keep_failed:
        os.remove(failed_log)
    cmd = ["ctest", "--test-dir", build_dir, "-j1", "--timeout", str(timeout),
           "--output-on-failure"] + label_args
    code, out, seconds = run(cmd, env)
    with open(log_path, "a", encoding="utf-8") as f:
        f.write(f"$ {' '.join(cmd)}\n{out}\n")
    failed = []
    if os.path.exists(failed_log):
        with open(failed_log, encoding="utf-8") as f:
            for line in f:
                line = line.strip()
                if line:
                    failed.append(line.split(":", 1)[1] if ":" in line else line)
    if code != 0 and not failed:
        failed = [f"(ctest exit code {code}, no test listed)"]
    excerpt = failure_excerpt(out)
    return failed, excerpt, seconds


def confirm(build_dir, failed, timeout, env, log_path):
    """Reruns the failed tests once (ctest --rerun-failed): returns (still failing, flaky).
    A mutant's failure is deterministic; a test that passes on the rerun failed by chance (a
    timing race of the failure-handling tests, for instance) and is not counted."""
    if not failed:
        return [], []
    again, _, _ = ctest(build_dir, ["--rerun-failed"], timeout, env, log_path, keep_failed=True)
    still = [t for t in failed if t in again]
    return still, [t for t in failed if t not in again]


def run_suite(build_dir, args, env, log_path, baseline_failures):
    """Unit tests, then (if none failed) the integration tests. Returns a result dict."""
    result = {"unit_failed": [], "integration_failed": [], "excerpt": [], "integration_run": False,
              "unit_seconds": 0.0, "integration_seconds": 0.0, "flaky": []}
    failed, excerpt, seconds = ctest(build_dir, ["-LE", "integration"], args.unit_timeout, env,
                                     log_path)
    result["unit_seconds"] = seconds
    failed, flaky = confirm(build_dir, [t for t in failed if t not in baseline_failures],
                            args.unit_timeout, env, log_path)
    result["unit_failed"], result["flaky"] = failed, flaky
    result["excerpt"] = excerpt
    if result["unit_failed"] or args.unit_only:
        return result
    failed, excerpt, seconds = ctest(build_dir, ["-L", "integration"], args.integration_timeout,
                                     env, log_path)
    result["integration_run"] = True
    result["integration_seconds"] = seconds
    failed, flaky = confirm(build_dir, [t for t in failed if t not in baseline_failures],
                            args.integration_timeout, env, log_path)
    result["integration_failed"] = failed
    result["flaky"] += flaky
    result["excerpt"] = excerpt
    return result


def headline(excerpt):
    """The first failure of an excerpt in one line (how much the test missed by)."""
    if not excerpt:
        return ""
    text = re.sub(r"^(\.\./)+", "", excerpt[0]).replace(": Failure ", ": ")
    return text if len(text) <= 300 else text[:297] + "..."


def markdown(report):
    lines = [
        "# Mutation check (issue 13)",
        "",
        f"Tree: {report['tree']}; run {report['started']} .. {report['finished']} "
        f"({report['wall_seconds'] / 60:.1f} min wall) on `{report['host']}`; "
        f"build -j{report['jobs']}, ctest -j1, OMP_NUM_THREADS={report['omp_num_threads']}.",
        "Generated by `tests/mutation/run_mutants.py`; mutants in `tests/mutation/mutants.py`.",
        "Unit tests (`ctest -LE integration`) run first; the integration tests (`ctest -L "
        "integration`) only for the mutants that no unit test caught.",
        "",
    ]
    if report.get("baseline"):
        b = report["baseline"]
        if b["failed"]:
            lines.append(f"Baseline (unmutated): **{len(b['failed'])} tests failed** and are not "
                         f"counted for any mutant: {', '.join(b['failed'])}.")
        else:
            lines.append(f"Baseline (unmutated): all tests pass (unit {b['unit_seconds']:.0f} s"
                         + (f", integration {b['integration_seconds']:.0f} s"
                            if b["integration_run"] else "") + ").")
        lines.append("")
    lines += ["| mutant | description | caught? | caught by (tests) | seconds |",
              "|---|---|---|---|---|"]
    for r in report["mutants"]:
        tests = r["unit_failed"] or r["integration_failed"]
        shown = ", ".join(f"`{t.split('  # ')[0]}`" for t in tests[:report["max_listed"]])
        if len(tests) > report["max_listed"]:
            shown += f" (+{len(tests) - report['max_listed']} more)"
        if r["status"] == "did not build":
            shown = "(build failed)"
        elif r["status"] == "survived" and not r["integration_run"]:
            shown = "(integration tests not run)"
        status = {"caught": "caught", "survived": "**survived**",
                  "did not build": "did not build"}[r["status"]]
        if r["status"] == "caught":
            status += " (unit)" if r["unit_failed"] else " (integration)"
        if r.get("flaky"):
            shown += (" " if shown else "") + "(failed once, passed on the rerun, not counted: " + \
                ", ".join(f"`{t}`" for t in r["flaky"]) + ")"
        lines.append(f"| `{r['id']}` | {r['description']} | {status} | {shown} | "
                     f"{r['seconds']:.0f} |")
    for mid, what, why in mutant_list.NOT_APPLICABLE:
        lines.append(f"| `{mid}` | {what} | {why} | | |")
    details = [(r["id"], headline(r["excerpt"])) for r in report["mutants"]
               if r["status"] != "survived" and r["excerpt"]]
    if details:
        lines += ["", "First failure message per mutant (from the ctest output; all failing tests "
                      "and more lines in the JSON):", ""]
        lines += [f"- `{mid}`: {text}" for mid, text in details if text]
    caught = sum(r["status"] == "caught" for r in report["mutants"])
    survived = [r["id"] for r in report["mutants"] if r["status"] == "survived"]
    broken = [r["id"] for r in report["mutants"] if r["status"] == "did not build"]
    lines += ["", f"{caught} of {len(report['mutants'])} caught"
              + (f"; survived: {', '.join(survived)}" if survived else "")
              + (f"; did not build: {', '.join(broken)}" if broken else "") + "."]
    for note in report.get("notes", []):
        lines += ["", note]
    return "\n".join(lines) + "\n"


def write_reports(report, out_md, out_json):
    report["finished"] = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
    report["wall_seconds"] = time.monotonic() - report["_start"]
    with open(out_md, "w", encoding="utf-8") as f:
        f.write(markdown(report))
    with open(out_json, "w", encoding="utf-8") as f:
        json.dump({k: v for k, v in report.items() if not k.startswith("_")}, f, indent=1)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog=__doc__.split("\n", 1)[1])
    p.add_argument("--only", help="comma-separated mutant ids (default: all)")
    p.add_argument("--rev", default="HEAD", help="git revision to copy (default HEAD)")
    p.add_argument("--working-tree", action="store_true",
                   help="copy the working tree (uncommitted changes included) instead of --rev")
    p.add_argument("--out", default="mutation_report.md",
                   help="markdown report (default ./mutation_report.md); the JSON goes next to "
                        "it with the extension .json")
    p.add_argument("--jobs", type=int, default=2, help="build parallelism (default 2)")
    p.add_argument("--keep", action="store_true", help="keep the copy and its build directory")
    p.add_argument("--workdir", help="use (or reuse) this directory for the copy instead of a "
                                     "fresh temporary one; an existing copy is reused as is")
    p.add_argument("--no-baseline", action="store_true",
                   help="skip the run of the unmutated suite")
    p.add_argument("--baseline-json",
                   help="take the baseline from the JSON of an earlier run of the same tree "
                        "(skips the baseline run)")
    p.add_argument("--unit-only", action="store_true",
                   help="never run the integration tests")
    p.add_argument("--unit-timeout", type=int, default=300, help="ctest --timeout of a unit test")
    p.add_argument("--integration-timeout", type=int, default=600,
                   help="ctest --timeout of an integration test")
    p.add_argument("--max-listed", type=int, default=6,
                   help="failing tests listed per mutant in the markdown table (JSON has all)")
    p.add_argument("--render", nargs="+", metavar="JSON",
                   help="only rewrite the markdown (--out) from the JSON of earlier runs; the "
                        "mutants of several JSON files are concatenated (header of the first)")
    p.add_argument("--note", action="append", default=[],
                   help="with --render: a paragraph appended to the markdown (repeatable)")
    p.add_argument("--check", action="store_true",
                   help="only check that every snippet occurs exactly once in the working tree")
    args = p.parse_args()

    selected = mutant_list.MUTANTS
    ids = [m["id"] for m in selected]
    if len(set(ids)) != len(ids):
        sys.exit("mutants.py: duplicate mutant ids")
    if args.only:
        wanted = [s.strip() for s in args.only.split(",") if s.strip()]
        unknown = [w for w in wanted if w not in ids]
        if unknown:
            sys.exit(f"unknown mutant id(s): {', '.join(unknown)}; known: {', '.join(ids)}")
        selected = [m for m in selected if m["id"] in wanted]

    if args.render:
        reports = []
        for path in args.render:
            with open(path, encoding="utf-8") as f:
                reports.append(json.load(f))
        for path, r in zip(args.render, reports):  # re-read the excerpts from the logs
            logs = os.path.splitext(path)[0] + "_logs"
            for m in r["mutants"]:
                log_file = os.path.join(logs, m["id"] + ".log")
                if os.path.isfile(log_file) and m["status"] == "caught":
                    with open(log_file, encoding="utf-8", errors="replace") as f:
                        m["excerpt"] = failure_excerpt(f.read())
        merged = reports[0]
        for other in reports[1:]:
            merged["mutants"] += other["mutants"]
            merged["wall_seconds"] += other["wall_seconds"]
            merged["finished"] = other["finished"]
        merged["max_listed"] = args.max_listed
        merged["notes"] = args.note
        with open(args.out, "w", encoding="utf-8") as f:
            f.write(markdown(merged))
        out_json = os.path.splitext(args.out)[0] + ".json"
        if os.path.abspath(out_json) not in [os.path.abspath(r) for r in args.render]:
            with open(out_json, "w", encoding="utf-8") as f:
                json.dump(merged, f, indent=1)
        print(f"wrote {args.out} and {out_json} ({len(merged['mutants'])} mutants)")
        return

    if args.check:
        try:
            for m in selected:
                check_edits(REPO, m)
        except MutantError as e:
            sys.exit(f"error: {e}")
        print(f"all {len(selected)} mutants apply to {REPO} (each snippet occurs exactly once)")
        return

    for tool in ("cmake", "ctest", "ccache", "git", "tar"):
        if shutil.which(tool) is None:
            sys.exit(f"error: {tool} not found on PATH")

    out_md = os.path.abspath(args.out)
    out_json = os.path.splitext(out_md)[0] + ".json"
    logs = os.path.splitext(out_md)[0] + "_logs"
    os.makedirs(logs, exist_ok=True)

    workdir = os.path.abspath(args.workdir) if args.workdir else tempfile.mkdtemp(
        prefix="lbmlsm-mutants-")
    src = os.path.join(workdir, "src")
    build_dir = os.path.join(src, "build")
    env = environment(workdir)
    if os.path.isdir(src):
        log(f"reusing the copy in {src}")
    else:
        os.makedirs(workdir, exist_ok=True)
        copy_tree(args, src)

    try:
        # Refuse the whole run before building if any mutant has rotted.
        for m in selected:
            check_edits(src, m)

        report = {"_start": time.monotonic(),
                  "started": datetime.datetime.now().strftime("%Y-%m-%d %H:%M"),
                  "tree": tree_label(src),
                  "host": os.uname().nodename, "jobs": args.jobs,
                  "omp_num_threads": env["OMP_NUM_THREADS"], "max_listed": args.max_listed,
                  "baseline": None, "mutants": []}

        if not os.path.isfile(os.path.join(build_dir, "CMakeCache.txt")):
            code, out, _ = run(["cmake", "-S", src, "-B", build_dir, "-DCMAKE_BUILD_TYPE=Release",
                                "-DCMAKE_CXX_COMPILER_LAUNCHER=ccache",
                                "-DCMAKE_C_COMPILER_LAUNCHER=ccache"], env)
            if code != 0:
                sys.exit(f"error: cmake configure failed:\n{out[-3000:]}")
        log("building the unmutated tree")
        ok, out, seconds = build(build_dir, args.jobs, env)
        if not ok:
            sys.exit(f"error: the unmutated tree does not build:\n{out[-3000:]}")
        log(f"built in {seconds:.0f} s")

        baseline_failures = set()
        if args.baseline_json:
            with open(args.baseline_json, encoding="utf-8") as f:
                report["baseline"] = json.load(f)["baseline"]
            baseline_failures = set(report["baseline"]["failed"])
            log(f"baseline from {args.baseline_json}: {len(baseline_failures)} failing tests")
        elif not args.no_baseline:
            log("baseline: running the unmutated suite")
            base = run_suite(build_dir, args, env, os.path.join(logs, "baseline.log"), set())
            baseline_failures = set(base["unit_failed"] + base["integration_failed"])
            if base["unit_failed"] and not args.unit_only:
                # run_suite stops after failing unit tests; the baseline needs both halves.
                failed, _, seconds = ctest(build_dir, ["-L", "integration"],
                                           args.integration_timeout, env,
                                           os.path.join(logs, "baseline.log"))
                base["integration_run"] = True
                base["integration_seconds"] = seconds
                baseline_failures |= set(failed)
            report["baseline"] = {"failed": sorted(baseline_failures),
                                  "unit_seconds": base["unit_seconds"],
                                  "integration_seconds": base["integration_seconds"],
                                  "integration_run": base["integration_run"]}
            log(f"baseline: {len(baseline_failures)} failing tests"
                + (f": {', '.join(sorted(baseline_failures))}" if baseline_failures else ""))

        for k, m in enumerate(selected, 1):
            log(f"mutant {k}/{len(selected)}: {m['id']}")
            start = time.monotonic()
            log_path = os.path.join(logs, f"{m['id']}.log")
            if os.path.exists(log_path):
                os.remove(log_path)
            originals = apply_mutant(src, m)
            entry = {"id": m["id"], "description": m["description"],
                     "edits": [{"file": e["file"], "snippet": e["snippet"],
                                "replacement": e["replacement"]} for e in m["edits"]],
                     "unit_failed": [], "integration_failed": [], "integration_run": False,
                     "excerpt": [], "build_seconds": 0.0, "unit_seconds": 0.0,
                     "integration_seconds": 0.0}
            try:
                ok, out, entry["build_seconds"] = build(build_dir, args.jobs, env)
                with open(log_path, "a", encoding="utf-8") as f:
                    f.write(out)
                if not ok:
                    entry["status"] = "did not build"
                    entry["excerpt"] = [l for l in out.splitlines() if "error" in l][:8]
                else:
                    entry.update(run_suite(build_dir, args, env, log_path, baseline_failures))
                    caught = entry["unit_failed"] or entry["integration_failed"]
                    entry["status"] = "caught" if caught else "survived"
            finally:
                revert_mutant(originals)
            entry["seconds"] = time.monotonic() - start
            report["mutants"].append(entry)
            tests = entry["unit_failed"] or entry["integration_failed"]
            log(f"  {entry['status']} ({entry['seconds']:.0f} s)"
                + (f" by {len(tests)} tests: {', '.join(tests[:6])}" if tests else ""))
            write_reports(report, out_md, out_json)  # partial results survive an interruption
        write_reports(report, out_md, out_json)
        log(f"wrote {out_md} and {out_json}")
    except MutantError as e:
        sys.exit(f"error: {e}")
    finally:
        if args.keep or args.workdir:
            log(f"kept {workdir}")
        else:
            shutil.rmtree(workdir, ignore_errors=True)


if __name__ == "__main__":
    main()
