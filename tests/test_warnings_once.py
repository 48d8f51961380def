"""Each warning shown once per location: sawblade leaves Python's warning filters alone.

Leaving a ``warnings.catch_warnings`` block tells Python the filters changed, which empties every
module's record of the warnings already shown: a library that used one on each call made its users
see the same warning again after every call.
"""

import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

import sawblade as sb
from sawblade.errors import SawbladeWarning, collecting, warn
from sawblade.lti.statespace import lu_factor
from sawblade.studies.designs import design

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _rig(tmp_path, factor):
    """The control rig at 10 terms (its sensor at x = 0.3 m = l/3 sits on a node of mode 3)."""
    text = (EXAMPLES / "narrow_rig_control.toml").read_text().replace("terms = 30", "terms = 10")
    text = text.replace("factor = 1.1 ", f"factor = {factor} ")
    path = tmp_path / f"rig{factor}.toml"
    path.write_text(text)
    return sb.load_study(path)


def test_two_designs_show_each_warning_once_per_location(tmp_path):
    studies = [_rig(tmp_path, factor) for factor in (1.1, 1.2)]   # two designs, not one design's cached result
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("default")
        for study in studies:
            design(study)   # one location for both
    texts = [str(w.message) for w in shown if issubclass(w.category, SawbladeWarning)]
    assert any("sits on a node of stationary mode 3" in t for t in texts)
    assert len(texts) == len(set(texts))      # before: each twice


def test_a_design_changes_no_warning_filter(tmp_path, monkeypatch):
    study = _rig(tmp_path, 1.3)
    changes = []
    real = warnings._filters_mutated
    monkeypatch.setattr(warnings, "_filters_mutated", lambda: (changes.append(1), real())[1])
    with warnings.catch_warnings():    # the test's own block: counted once when it is left
        warnings.simplefilter("ignore")
        changes.clear()
        design(study)
        assert changes == []


def test_collecting_keeps_the_warnings_of_its_block_innermost_first():
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("always")
        with collecting() as outer:
            warn("a")
            with collecting() as inner:
                warn("b", RuntimeWarning)
            warn("c")
        warn("d")
    assert inner == [("b", RuntimeWarning)]
    assert outer == [("a", SawbladeWarning), ("c", SawbladeWarning)]
    assert [(str(w.message), w.category) for w in shown] == [("d", SawbladeWarning)]
    assert shown[0].filename == __file__


def test_collecting_keeps_only_its_own_threads_warnings():
    """Another thread's warning, issued while a block is open, is issued as usual (before, the blocks were
    process-wide: it went into the block, was re-emitted as that block's or dropped with it)."""
    import threading

    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("always")
        with collecting() as own:
            warn("mine")
            worker = threading.Thread(target=warn, args=("the worker's",))
            worker.start()
            worker.join()
    assert own == [("mine", SawbladeWarning)]
    assert [str(w.message) for w in shown] == ["the worker's"]


def test_lu_factor_is_scipys_without_the_singular_warning():
    A = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [1.0, 0.0, 1.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lu, piv = lu_factor(A)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        expected = scipy.linalg.lu_factor(A)
    np.testing.assert_array_equal(lu, expected[0])
    np.testing.assert_array_equal(piv, expected[1])
    assert np.min(np.abs(np.diag(lu))) == 0.0
    assert lu_factor(np.zeros((0, 0)))[0].shape == (0, 0)

