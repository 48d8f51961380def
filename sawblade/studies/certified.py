"""Certified stability ranges of a robustness grid: each numeric axis decided between its samples."""

from __future__ import annotations

import itertools
import json
import math

from ..errors import NumericalError, StudyError
from ..files import write_text

__all__ = ["certify_grid", "certified_section", "stable_ranges_text", "DesignPointCertificates"]


def stable_ranges_text(intervals):
    """``"0 to 33.45, 40 to 60"``: certified stable intervals in words (``"stable nowhere"`` without any: a bare
    "none (certified)" read as "no certificate")."""
    return ", ".join(f"{lo:.6g} to {hi:.6g}" for lo, hi in intervals) or "stable nowhere"


class DesignPointCertificates:
    """The certificates of a study's loops at its design point, each computed once for the report.

    A ``[[robustness.grid]]`` over one parameter and a ``[[robustness.limit]]``
    over the same parameter certify the same loops at the same point over
    nested intervals (the cutting load 0-30 kN/m of the H2 grid inside the
    0-60 kN/m of the limit): the widest interval asked for (:meth:`plan`) is
    certified and the others are read off it
    (:meth:`sawblade.closedloop.guardian.StabilityCertificate.restricted`).

    Parameters
    ----------
    model : ParametricSystem
        The study's model at its design point.
    """

    def __init__(self, model):
        self.model = model
        self._planned = {}   # parameter -> intervals to be asked for
        self._done = {}      # (loop, parameter) -> [certificates]

    def plan(self, parameter, interval):
        """Say that ``interval`` of ``parameter`` will be asked for (at every loop)."""
        key = self.model.parameter_key(parameter)
        self._planned.setdefault(key, []).append(tuple(float(x) for x in interval))

    def certify(self, label, K, parameter, interval):
        """:func:`sawblade.closedloop.certify.certify_stability` of loop ``label`` (``K`` None: the open loop)."""
        from ..closedloop.certify import certify_stability

        key = self.model.parameter_key(parameter)
        lo, hi = (float(x) for x in interval)
        done = self._done.setdefault((label, key), [])
        for cert in done:
            if cert.interval[0] <= lo and hi <= cert.interval[1]:
                return cert if tuple(cert.interval) == (lo, hi) else cert.restricted((lo, hi))
        wider = [(a, b) for a, b in self._planned.get(key, []) if a <= lo and hi <= b]
        a, b = min(wider, key=lambda ab: ab[0] - ab[1]) if wider else (lo, hi)   # the widest that holds it
        if (a, b) != (lo, hi):
            try:
                cert = certify_stability(self.model, K, key, (a, b))
            except (StudyError, NumericalError):   # undecided over the wider one: that section will say so
                pass
            else:
                done.append(cert)
                return cert.restricted((lo, hi))
        cert = certify_stability(self.model, K, key, (lo, hi))
        done.append(cert)
        return cert


def certify_grid(study, controllers, grid_spec, certificates=None, progress=None):
    """Certificates over each axis of a ``[[robustness.grid]]``, at every sample of the other axes.

    Parameters
    ----------
    study : Study
    controllers : dict of str to control.StateSpace
        Fixed controllers (``u = -K y``); the open loop is certified too (name ``"open loop"``).
    grid_spec : GridSpec
    certificates : DesignPointCertificates, optional
        Where the certificates at the study's own design point (an axis with no
        other axis beside it) are kept and shared with the other sections.
    progress : bool or str, optional
        A progress bar on standard error over the certificates (a string: its title).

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
    from ..progress import progress_bar

    entries = []
    loops = {"open loop": None, **controllers}
    lines = []   # (axis, its interval, the other axes and their values)
    for axis, values in zip(grid_spec.names, grid_spec.values):
        interval = (float(min(values)), float(max(values)))
        if len(values) < 3 or not interval[0] < interval[1] or axis.startswith("disturbance."):
            continue  # two values are two configurations, not a range; stability does not depend on a disturbance
        others = [(n, v) for n, v in zip(grid_spec.names, grid_spec.values) if n != axis]
        lines.append((axis, interval, others))
    bar = progress_bar(progress, "certified stability", unit="certificate",
                       total=len(loops) * sum(math.prod(len(v) for _, v in others) for _, _, others in lines))
    for axis, interval, others in lines:
        for point in itertools.product(*[list(map(float, v)) for _, v in others]) or [()]:
            at = dict(zip([n for n, _ in others], point))
            local = study
            for name, value in at.items():
                local = local.replace(name, value)
            model = local.model()
            shared = certificates if certificates is not None and not at else None
            for label, K in loops.items():
                base = {"controller": label, "parameter": axis, "interval": list(interval), "at": at}
                try:
                    entry = (shared.certify(label, K, axis, interval) if shared is not None
                             else certify_stability(model, K, axis, interval)).to_dict()
                except (StudyError, NumericalError) as exc:
                    entries.append({**base, "undecided": str(exc)})
                    continue
                finally:
                    bar.update(1)
                entries.append({**entry, **base})
    bar.close()
    return entries


def certified_section(report, entries, title, out, stem, files, findings=None):
    """A report section with the certified stable ranges; the entries are also saved as ``stem.json``.

    ``findings`` (:class:`sawblade.studies.summary.Findings`) gets each loop's certified ranges.
    """
    path = out / f"{stem}.json"
    write_text(path, json.dumps(entries, indent=1))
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
                          + (f" ({fixed})" if fixed else "") + f": {stable_ranges_text(e['stable_intervals'])} "
                          + (f"(certified over {e['interval'][0]:g} to {e['interval'][1]:g})" if "interval" in e
                             else "(certified)"))
    if not rows:
        sec.text("Nothing to certify here: the loop's stability does not depend on a disturbance's position, and an "
                 "axis of fewer than three values is a set of configurations, not a range.")
    else:
        sec.table(["loop", "parameter", "fixed", "certified stable for", "crossings"], rows)
    sec.files([f"{stem}.json"])
    return sec
