"""Campaign files: several study files run into one report."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from ..bounds import MAX_ITEMS, brief, usable_cores
from ..errors import StudyError
from .parse import load_study
from .read import read_toml
from .spec import Campaign

__all__ = ["is_campaign", "campaign_table", "load_campaign", "campaign_workers", "campaign_plan", "REPORT_NAME"]

#: the report a campaign writes at the top of its output folder (each study's files go into a folder of its name)
REPORT_NAME = "report.html"


def campaign_workers(studies, scheduler=None, requested=None):
    """How many studies :func:`sawblade.studies.run_campaign` runs at once.

    ``requested`` (``--workers``; default one per usable core), at most one
    per study; 1 with a ``scheduler`` (the studies then run one by one, their
    grids on the cluster), and 1 where worker processes cannot start: a
    script read from standard input (``python - < script.py``), which a fork
    server's or a spawned worker runs again from a file of that name (the
    same report, one study after another).
    """
    if scheduler is not None or studies < 2 or not _main_runs_again():
        return 1
    return max(1, min(usable_cores() if requested is None else int(requested), studies))


def _main_runs_again():
    """True unless the main script is named by a file that does not exist (``<stdin>``), which a worker process
    started by multiprocessing's fork server or ``spawn`` would fail to run again."""
    main = sys.modules.get("__main__")
    if getattr(getattr(main, "__spec__", None), "name", None) is not None:   # python -m: run again by name
        return True
    path = getattr(main, "__file__", None)
    return path is None or os.path.isfile(path)


def campaign_plan(source, count, workers):
    """The line a campaign run starts with when its studies run at once (None when they run one by one).

    Parameters
    ----------
    source : str or Path
        The campaign file.
    count : int
        Its studies.
    workers : int
        How many run at once.
    """
    if workers == 1:
        return None
    return f"{Path(source).name}: {count} studies, {workers} at a time (one process each, the largest first)"


def is_campaign(path):
    """True if ``path`` is a TOML file with a ``[campaign]`` table."""
    try:
        return "campaign" in read_toml(Path(path))
    except StudyError:
        return False


def campaign_table(path):
    """The checked ``[campaign]`` table of a campaign file, its studies not yet parsed (each file is read only to
    refuse a campaign file among them)::

        [campaign]
        title = "..."
        studies = ["a.toml", "b.toml"]   # relative to the campaign file

    Returns
    -------
    (str, list of Path)
        The title and the study files.

    Raises
    ------
    StudyError
        For unknown keys, a missing or too long list, two studies of one name, or a campaign file (this one or
        another) listed as a study.
    """
    path = Path(path)
    data = read_toml(path)
    for key in data:
        if key != "campaign":
            raise StudyError(f"{path}: unknown section {key!r} in a campaign file (only [campaign])")
    table = data["campaign"]
    if not isinstance(table, dict):
        raise StudyError(f"{path}: campaign = {brief(table)}: expected a table [campaign]")
    for key in table:
        if key not in ("title", "studies"):
            raise StudyError(f"{path}: unknown key 'campaign.{key}' (allowed: title, studies)")
    studies = table.get("studies")
    if not isinstance(studies, list) or not studies or not all(isinstance(s, str) and s for s in studies):
        raise StudyError(f"{path}: campaign.studies = {brief(studies)}: expected a non-empty list of study files")
    if len(studies) > MAX_ITEMS:
        raise StudyError(f"{path}: campaign.studies: {len(studies)} studies; allowed: at most {MAX_ITEMS}")
    title = table.get("title", f"sawblade campaign: {path.name}")
    if not isinstance(title, str):
        raise StudyError(f"{path}: campaign.title = {brief(title)}: expected a string")
    stems = [Path(s).stem for s in studies]
    for k, stem in enumerate(stems):  # each study writes into out/STEM, beside the campaign's report.html
        if stem.startswith(".") or stem == REPORT_NAME:
            raise StudyError(f"{path}: campaign.studies[{k}] = {studies[k]!r}: its output folder would be "
                             f"{stem!r} in the campaign's folder (allowed: a file name that does not start with '.' "
                             f"and is not {REPORT_NAME}.toml)")
    for k, stem in enumerate(stems):
        if stem in stems[:k]:
            j = stems.index(stem)
            raise StudyError(f"{path}: campaign.studies[{k}] = {studies[k]!r}: campaign.studies[{j}] = "
                             f"{studies[j]!r} has the same file name (their output folders, {stem!r}, would collide)")
    files = [path.parent / s for s in studies]
    for k, study in enumerate(files):
        if is_campaign(study):
            this = " (this one)" if study.resolve() == path.resolve() else ""
            raise StudyError(f"{path}: campaign.studies[{k}] = {studies[k]!r}: is a campaign file{this}, not a study "
                             "(a campaign lists study files; campaigns do not nest)")
    return title, files


def load_campaign(path):
    """Read a campaign file (:func:`campaign_table`) and every study it lists.

    Raises
    ------
    StudyError
        As :func:`campaign_table`, or for any problem in a listed study.
    """
    title, studies = campaign_table(path)
    return Campaign(str(path), title, tuple(load_study(s) for s in studies))
