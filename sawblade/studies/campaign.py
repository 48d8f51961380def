"""A ``[campaign]``: several studies into one report, run at once in worker processes.

This module imports only what the main process needs to start the workers and
gather their sections (the report, the plan line). The workers are forked from
one server process that imports the analyses once (:func:`worker_context`,
:mod:`sawblade.studies.preload`), while the main process checks the studies;
where the platform has no fork server, each worker imports them itself.
"""

from __future__ import annotations

import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from ..bounds import CORES_VARIABLE, blas_threads, check_flag, usable_cores
from ..errors import SawbladeWarning, StudyError, warn
from ..optional import hide
from ..progress import check_progress, progress_bar
from ..study.campaign import REPORT_NAME, campaign_plan, campaign_workers
from ..study.controllers import check_mode_counts
from .output import mark_unfinished, output_lock, run_footer

__all__ = ["run_campaign", "start_worker", "exit_with_parent", "worker_context"]

#: the module a campaign's fork server imports before it forks the workers
PRELOAD = "sawblade.studies.preload"


def run_campaign(campaign, out_dir, progress=None, scheduler=None, workers=None, announce=True):
    """Run several studies into one report (the flagship study).

    Parameters
    ----------
    campaign : Campaign
        From :func:`sawblade.study.load_campaign`.
    out_dir : path
        The report goes to ``out_dir/report.html``; each study's data and
        figures to ``out_dir/<study file stem>/``.
    progress, scheduler
        As :func:`sawblade.studies.run.run_study`.
    workers : int, optional
        Studies run at once, each in its own process, the largest first
        (default: one per usable core, at most one per study; 1 with a
        ``scheduler``); more than the studies runs one per study. The report
        is the same whatever the number: its sections keep the campaign's
        order, and each study's warnings are issued again here, in that order.
    announce : bool
        Start with :func:`sawblade.study.campaign.campaign_plan`'s line on
        standard error (False: the caller has written it).

    Returns
    -------
    dict
        ``{"report": path, "files": [paths]}``.

    Raises
    ------
    StudyError
        When another run is writing into ``out_dir`` (see :func:`sawblade.studies.run.run_study`), a study keeps
        more modes than its model has (:func:`sawblade.study.controllers.check_mode_counts`), or ``workers`` is
        less than 1.
    """
    check_progress(progress)
    announce = check_flag("announce", announce)
    if workers is not None and (not isinstance(workers, (int, np.integer)) or isinstance(workers, bool)
                                or workers < 1):
        raise StudyError(f"workers = {workers!r}: expected an integer, at least 1")
    # the workers' server imports the analyses while the studies are checked
    context = worker_context() if campaign_workers(len(campaign.studies), scheduler, workers) > 1 else None
    for study in campaign.studies:  # before the folder is made, or any study runs
        check_mode_counts(study)
    out = Path(out_dir)
    with output_lock(out):
        mark_unfinished(out, campaign.source)
        return _run_campaign(campaign, out, progress, scheduler, workers, announce, context)


def _study_part(study, out, prefix, folder, progress, blas_threads):
    """One study of a campaign in a worker process: its sections, files and warnings."""
    from threadpoolctl import threadpool_limits

    from ..report import Report
    from .run import run_study

    report = Report("")
    report.prefix, report.folder = prefix, folder
    with warnings.catch_warnings(record=True) as caught, threadpool_limits(blas_threads):
        warnings.simplefilter("always", SawbladeWarning)
        result = run_study(study, out, progress=progress, report=report)
    said = [(w.category, str(w.message)) for w in caught]
    return report.sections, result["files"], said


def worker_context():
    """The multiprocessing context a campaign's workers start in.

    A fork server (Linux) that imports :data:`PRELOAD` once, started here so
    that it imports while the caller goes on; each worker is forked from it
    with the analyses loaded. ``spawn`` elsewhere (macOS's system libraries
    are not safe to fork once loaded): each worker then imports them itself.
    """
    import multiprocessing

    if not sys.platform.startswith("linux") or "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    from multiprocessing import forkserver

    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload([PRELOAD])
    forkserver.ensure_running()
    return context


def _alive(pid):
    """True while a process ``pid`` exists."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:   # there, but another user's
        pass
    return True


def exit_with_parent(parent, poll=1.0):
    """In a campaign's worker process: end it within ``poll`` seconds [s] of the main process ``parent`` (a pid)
    ending.

    A worker waits on a pipe whose writing end it holds itself (the pool's
    queue), so when the main process is killed outright (SIGKILL, no clean-up)
    the worker would never see end-of-file and live on idle. The worker ends
    when its own parent changes (the main process, or the fork server it was
    forked from, which ends with the main process) or the main process is gone.
    """
    import threading

    first = os.getppid()

    def watch():
        while True:
            time.sleep(poll)
            if os.getppid() != first or not _alive(parent):
                os._exit(3)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def start_worker(parent, cores, poll=1.0):
    """A campaign's worker process at its start: its threads held to ``cores`` (its share of the machine's:
    :data:`sawblade.bounds.CORES_VARIABLE`), and ended within ``poll`` seconds [s] of its parent ``parent``
    (a pid) ending (:func:`exit_with_parent`); dask hidden (:func:`sawblade.optional.hide`: pint and xarray
    look for it, 0.5 s).

    Two workers on two cores that each thread their stability limits over both cores only take turns on
    them, at a cost (the flagship: 7.3 s less wall on average with one thread each, over four alternating
    pairs of runs; ``benchmarks/RESULTS.md``).
    """
    os.environ[CORES_VARIABLE] = str(int(cores))
    hide("dask")   # a worker runs its study in this process (a campaign with a scheduler has none)
    exit_with_parent(parent, poll)


def _study_size(study):
    """Ritz coordinates of a study's model (its terms multiplied out): which studies to start first."""
    terms = np.atleast_1d(np.asarray(study.discretisation.terms, dtype=float))
    return float(np.prod(terms))


def _run_campaign(campaign, out, progress, scheduler, workers=None, announce=True, context=None):
    from ..report import Report, software_versions

    started = time.perf_counter()
    report = Report(campaign.title)
    sec = report.section("Contents")
    sec.text(f"{len(campaign.studies)} studies from {Path(campaign.source).name}, each section titled by its "
             "study file; every study's data and figures are in the folder of its name. The studies' summaries "
             "come first, then their sections in order.")
    sec.table(["study", "blade", "actuators", "sensors", "controllers"],
              [[Path(s.source).name, s.blade.model, len(s.actuators), len(s.sensors),
                ", ".join(c["name"] for c in s.controllers) or "none"] for s in campaign.studies])
    files = []
    count = len(campaign.studies)
    stems = [Path(study.source).stem for study in campaign.studies]
    workers = campaign_workers(count, scheduler, workers)
    summaries = []  # each study's first section: its summary, moved to the top
    if workers == 1:
        from .run import run_study

        for study, stem in zip(campaign.studies, stems):
            report.prefix, report.folder = f"{stem}: ", stem
            summaries.append(len(report.sections))
            files += run_study(study, out / stem, progress=progress, scheduler=scheduler, report=report)["files"]
    else:
        from concurrent.futures import ProcessPoolExecutor

        blas = blas_threads()  # what each worker process is limited to
        if announce:
            print(campaign_plan(campaign.source, count, workers), file=sys.stderr, flush=True)
        order = sorted(range(count), key=lambda k: -_study_size(campaign.studies[k]))  # the largest first
        waiting = [stems[k] for k in order[workers:]]

        quiet = progress is not None and not progress

        def say_started(names):
            # a worker is silent for seconds while the analyses are imported and it builds its model
            if names and not quiet:
                print(f"started: {', '.join(names)} (the analyses are imported, then each study builds its model)",
                      file=sys.stderr, flush=True)

        def finished(job, stem):
            if not quiet:
                print(f"{stem}: finished, {time.perf_counter() - started:.0f} s into the campaign", file=sys.stderr,
                      flush=True)
            say_started([waiting.pop(0)] if waiting else [])  # the pool takes the next study in the order submitted

        share = max(1, usable_cores() // workers)   # each worker's cores for its own threads
        context = context or worker_context()
        with ProcessPoolExecutor(workers, mp_context=context, initializer=start_worker,
                                 initargs=(os.getpid(), share)) as pool:
            # said first: the first submissions wait for the fork server's imports, which a bar counts
            say_started([stems[k] for k in order[:workers]])
            forked = context.get_start_method() == "forkserver"
            bar = progress_bar(forked and not quiet and f"{Path(campaign.source).name}: the analyses imported once, "
                               "for every study's process", "", unit="s")
            jobs = {}
            for k in order:
                jobs[k] = pool.submit(_study_part, campaign.studies[k], out / stems[k], f"{stems[k]}: ", stems[k],
                                      progress, blas)
            bar.close()
            for k in order:
                jobs[k].add_done_callback(lambda job, stem=stems[k]: finished(job, stem))
            for job in (jobs[k] for k in range(count)):  # in the campaign's order
                sections, part_files, said = job.result()
                summaries.append(len(report.sections))
                report.sections += sections
                files += part_files
                for category, message in said:
                    warn(message, category, stacklevel=2)
    report.sections = ([report.sections[0]] + [report.sections[k] for k in summaries]
                       + [s for k, s in enumerate(report.sections) if k and k not in summaries])
    report.prefix, report.folder = "", ""
    sec = report.section("Settings and software")
    sec.preformatted(Path(campaign.source).read_text())
    sec.table(["software", "version"], software_versions())
    report.footer = run_footer(started)
    path = report.write(out / REPORT_NAME)
    return {"report": str(path), "files": files}
