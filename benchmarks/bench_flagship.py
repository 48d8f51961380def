"""The flagship report end to end, against a fixed LAPACK workload (issue 12).

    python benchmarks/bench_flagship.py [--workers N] [--keep DIR] [--threads 1]
                                        [--write benchmarks/RESULTS.md]

Runs ``sawblade run examples/flagship.toml --out DIR`` as a separate process
(what a user types, imports included), reads its standard error as it comes
and timestamps every line (tqdm's carriage returns count as lines), and times
a fixed one-thread LAPACK workload before and after in this process: 40
eigendecompositions (``numpy.linalg.eig``) of one 200 x 200 random matrix,
best of 3. The flagship's time is reported as a ratio to that workload, so
that runs on busy or other machines compare (target: at most 25; about 95 on
main before issue 12).

The split by stage comes from the command's own stage headers
(``[k/n] study: stage``): each stage lasts until the next header of the same
study. Also recorded: the time to the first line on standard error and the
longest silent stretch (no line at all) during the run.
"""

from __future__ import annotations

import argparse
import datetime
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import results  # benchmarks/results.py: machine facts and RESULTS.md sections

HEADING = "## The flagship report end to end (issue 12)"
ROOT = Path(__file__).resolve().parent.parent
FLAGSHIP = ROOT / "examples" / "flagship.toml"
#: a stage header; searched, not matched: another process's progress bar may stand before it in the same line
STAGE = re.compile(r"\[\d+/\d+\] ([^:\s]+): (.*)$")
#: a campaign's line when one of its studies has finished
FINISHED = re.compile(r"(?:^|\s)([^:\s]+): finished, ")


def parse(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=None, help="sawblade run --workers (default: the command's)")
    ap.add_argument("--keep", metavar="DIR", default=None,
                    help="write the report here, the baseline's in DIR_baseline (default: a temporary folder)")
    ap.add_argument("--study", default=str(FLAGSHIP), help="the campaign file (default examples/flagship.toml)")
    ap.add_argument("--baseline", metavar="CHECKOUT", default=None,
                    help="also run the command with the sawblade of this checkout (e.g. main), first, in the same run")
    results.add_common_arguments(ap, threads=1)
    return ap.parse_args(argv)


def lapack_workload(repeat=3, count=40, size=200):
    """Best of ``repeat`` seconds for ``count`` eigendecompositions of one ``size`` x ``size`` random matrix."""
    import numpy as np

    A = np.random.default_rng(1234).standard_normal((size, size))
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(count):
            np.linalg.eig(A)
        best = min(best, time.perf_counter() - start)
    return best


def run_flagship(study, out, workers=None, root=ROOT):
    """Run the command; ``(seconds, returncode, [(time, line)], stdout)`` with stderr lines timestamped."""
    cmd = [sys.executable, "-m", "sawblade.cli", "run", str(study), "--out", str(out)]
    if workers is not None:
        cmd += ["--workers", str(workers)]
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    lines = []
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=str(root))
    out_text = []
    reader = threading.Thread(target=lambda: out_text.append(proc.stdout.read().decode(errors="replace")))
    reader.start()
    buffer = b""
    while True:
        chunk = proc.stderr.read1(65536) if hasattr(proc.stderr, "read1") else proc.stderr.read(1)
        if not chunk:
            break
        now = time.perf_counter() - start
        buffer += chunk
        parts = re.split(rb"[\r\n]", buffer)
        buffer = parts.pop()
        for part in parts:
            if part.strip():
                lines.append((now, part.decode(errors="replace")))
    if buffer.strip():
        lines.append((time.perf_counter() - start, buffer.decode(errors="replace")))
    code = proc.wait()
    reader.join()
    return time.perf_counter() - start, code, lines, "".join(out_text)


def stages(lines, total):
    """``{study: [(stage, seconds)]}`` and ``{study: seconds}`` from the stage lines.

    Each stage lasts until the next stage line of its study; the last one
    (``report``) until the study's ``finished`` line (a campaign's), else the
    end of the run. A study's span runs from its first stage line to that end.
    """
    marks, finished = {}, {}
    for t, line in lines:
        m = STAGE.search(line)
        if m:
            marks.setdefault(m.group(1), []).append((t, m.group(2)))
        done = FINISHED.search(line)
        if done:
            finished.setdefault(done.group(1), t)
    split, spans = {}, {}
    for study, items in marks.items():
        end = finished.get(study, total)
        ends = [t for t, _ in items[1:]] + [end]
        split[study] = [(text, e - t) for (t, text), e in zip(items, ends)]
        spans[study] = end - items[0][0]
    return split, spans


def silent(lines, total):
    """Longest stretch [s] without a line on stderr, where it ended, and the line before it."""
    times = [0.0] + [t for t, _ in lines] + [total]
    texts = [""] + [text for _, text in lines]
    gaps = [(b - a, b, before) for a, b, before in zip(times[:-1], times[1:], texts)]
    return max(gaps)


def report(data):
    m = results.machine()
    when = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    ref = min(data["reference"])
    out = [HEADING, "", f"Run {when}:", "", "```",
           "python benchmarks/bench_flagship.py --threads 1 --write benchmarks/RESULTS.md"
           + (f" --workers {data['workers']}" if data["workers"] is not None else "")
           + (f" --baseline {data['baseline_root']}" if data.get("baseline") else ""), "```", ""]
    out.append(f"`sawblade run examples/flagship.toml` as a separate process (imports included), exit status "
               f"{data['code']}; LAPACK workload: 40 `numpy.linalg.eig` of one 200 x 200 matrix, best of 3, "
               f"{data['reference'][0]:.3f} s before and {data['reference'][1]:.3f} s after the run.")
    out += ["", "| quantity | value |", "|---|---:|",
            f"| flagship, end to end [s] | {data['total']:.1f} |",
            f"| LAPACK workload (the lesser) [s] | {ref:.3f} |",
            f"| **ratio** (target <= 25; ~95 on main before) | **{data['total'] / ref:.1f}** |",
            f"| first line on stderr after [s] | {data['first']:.2f} |",
            *([f"| baseline ({data['baseline_root']}), end to end [s] | {data['baseline'][0]:.1f} |",
               f"| baseline ratio | {data['baseline'][0] / ref:.1f} |",
               f"| baseline / this | {data['baseline'][0] / data['total']:.2f} |"] if data.get("baseline") else []),
            f"| longest silent stretch on stderr [s] | {data['silent'][0]:.1f} (ending at {data['silent'][1]:.1f} s, "
            f"after `{data['silent'][2].strip()[:80]}`) |",
            ""]
    out += ["| study | first stage line to finished [s] | ratio to the workload |", "|---|---:|---:|"]
    for study, span in data["spans"].items():
        out.append(f"| {study} | {span:.1f} | {span / ref:.1f} |")
    out += ["", "Stages longer than 1 s, by study (each lasts until the next stage line of its study; studies "
                "may run at once, one process each):", "", "| study | stage | [s] |", "|---|---|---:|"]
    for study, items in data["split"].items():
        for text, seconds in items:
            if seconds >= 1.0:
                out.append(f"| {study} | {text} | {seconds:.1f} |")
    out += ["", "Machine:", ""] + [f"- {k}: {v}" for k, v in m.items()]
    return "\n".join(out) + "\n"


def main(args):
    data = {"workers": args.workers}
    for kept in ([Path(args.keep), Path(args.keep + "_baseline")] if args.keep else []):
        if kept.exists() and any(kept.iterdir()):   # a run into it would resume the saved grids, not time them
            sys.exit(f"bench_flagship: --keep {args.keep}: {kept} is not empty; give a new folder")
    before = lapack_workload()
    with tempfile.TemporaryDirectory() as tmp:
        if args.baseline:
            where = Path(args.keep + "_baseline") if args.keep else Path(tmp) / "baseline"
            seconds, base_code, _, _ = run_flagship(args.study, where, root=Path(args.baseline))
            data["baseline"], data["baseline_root"] = (seconds, base_code), args.baseline
        out = Path(args.keep) if args.keep else Path(tmp) / "flagship"
        total, code, lines, stdout = run_flagship(args.study, out, args.workers)
    after = lapack_workload()
    data.update(reference=(before, after), total=total, code=code, lines=lines)
    data["first"] = lines[0][0] if lines else total
    data["silent"] = silent(lines, total)
    data["split"], data["spans"] = stages(lines, total)
    text = report(data)
    print(text)
    if code != 0:
        print("\n".join(line for _, line in lines[-20:]), file=sys.stderr)
    if args.write:
        results.write_section(args.write, HEADING, text)
    return data


if __name__ == "__main__":
    ARGS = parse()
    results.set_threads(ARGS.threads)
    main(ARGS)
