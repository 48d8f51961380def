"""Certified stability ranges of a robustness grid: each numeric axis decided between its samples."""

from __future__ import annotations

import itertools
import json
import math

from ..errors import NumericalError, StudyError

__all__ = ["certify_grid", "certified_section", "stable_ranges_text"]


def stable_ranges_text(intervals):
    """``"0 to 33.45, 40 to 60"``: certified stable intervals in words (``"none"`` without any)."""
    return ", ".join(f"{lo:.6g} to {hi:.6g}" for lo, hi in intervals) or "none"


def certify_grid(study, controllers, grid_spec):
    """Certificates over each axis of a ``[[robustness.grid]]``, at every sample of the other axes.

    Parameters
    ----------
    study : Study
    controllers : dict of str to control.StateSpace
        Fixed controllers (``u = -K y``); the open loop is certified too (name ``"open loop"``).
    grid_spec : GridSpec

    Axes of fewer than three values (two configurations, such as ``eta = [1, 0]``) and disturbance
    positions (the loop's stability does not depend on them) are not certified.

    Returns
    -------
    list of dict
        CONFIG.md's certificate entries (:meth:`StabilityCertificate.to_dict`) with ``controller``
        and ``at`` (the other axes' values); an axis the certificate cannot decide (a parameter
        that does not enter polynomially, an undamped model) gives ``{"undecided": reason}``.
    """
    from ..closedloop.certify import certify_stability

    entries = []
    loops = {"open loop": None, **controllers}
    for axis, values in zip(grid_spec.names, grid_spec.values):
        interval = (float(min(values)), float(max(values)))
        if len(values) < 3 or not interval[0] < interval[1] or axis.startswith("disturbance."):
            continue  # two values are two configurations, not a range; stability does not depend on a disturbance
        others = [(n, v) for n, v in zip(grid_spec.names, grid_spec.values) if n != axis]
        for point in itertools.product(*[list(map(float, v)) for _, v in others]) or [()]:
            at = dict(zip([n for n, _ in others], point))
            local = study
            for name, value in at.items():
                local = local.replace(name, value)
            model = local.model()
            for label, K in loops.items():
                base = {"controller": label, "parameter": axis, "interval": list(interval), "at": at}
                try:
                    entry = certify_stability(model, K, axis, interval).to_dict()
                except (StudyError, NumericalError) as exc:
                    entries.append({**base, "undecided": str(exc)})
                    continue
                entries.append({**entry, **base})
    return entries


def certified_section(report, entries, title, out, stem, files, findings=None):
    """A report section with the certified stable ranges; the entries are also saved as ``stem.json``.

    ``findings`` (:class:`sawblade.studies.summary.Findings`) gets each loop's certified ranges.
    """
    path = out / f"{stem}.json"
    path.write_text(json.dumps(entries, indent=1))
    files.append(path)
    sec = report.section(f"{title}: certified stability")
    sec.text("Stability decided for every value of each axis between its first and last sample (not only at the "
             "samples), with the other axes at their samples: the exact imaginary-axis crossings of the closed "
             "loop's eigenvalues (guardian map, MODEL.md section 7), each verified by the eigenvalues either side.")
    rows = []
    for e in entries:
        fixed = ", ".join(f"{k} = {v:g}" for k, v in e["at"].items())
        parameter = findings.title_of(e["parameter"]) if findings is not None else e["parameter"]
        if "undecided" in e:
            rows.append([e["controller"], parameter, fixed, "undecided", e["undecided"]])
            if findings is not None:
                findings.note(e["controller"], "stable", f"{findings.title_of(e['parameter'])}"
                              + (f" ({fixed})" if fixed else "") + ": undecided by the certificate")
            continue
        crossings = "; ".join(f"{c['kind']} at {c['value']:.8g} ({c['frequency_rad_s'] / (2 * math.pi):.4g} Hz, "
                              f"{c['direction']})" for c in e["crossings"]) or "none"
        rows.append([e["controller"], parameter, fixed, stable_ranges_text(e["stable_intervals"]), crossings])
        if findings is not None:
            findings.note(e["controller"], "stable", f"{findings.title_of(e['parameter'])}"
                          + (f" ({fixed})" if fixed else "") + f": {stable_ranges_text(e['stable_intervals'])} (certified)")
    if not rows:
        sec.text("Nothing to certify here: the loop's stability does not depend on a disturbance's position, and an "
                 "axis of fewer than three values is a set of configurations, not a range.")
    else:
        sec.table(["loop", "parameter", "fixed", "certified stable for", "crossings"], rows)
    sec.files([f"{stem}.json"])
    return sec
