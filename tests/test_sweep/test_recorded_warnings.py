"""velosim.sweep.kinds.recorded_warnings: the per-design warnings column's recorder."""

import warnings

import pytest

from velosim.errors import ParameterError, VelosimNote, VelosimWarning
from velosim.sweep.kinds import recorded_warnings


def _issue(*items):
    for category, text in items:
        warnings.warn(text, category, stacklevel=2)


def test_velosim_warnings_are_recorded_not_shown_and_every_one_kept(recwarn):
    for _ in range(2):      # the same text from the same line: recorded each time
        with recorded_warnings() as texts:
            _issue((VelosimWarning, "IByy = 12.9 past IBxx + IBzz"),
                   (VelosimWarning, "IByy = 12.9 past IBxx + IBzz"))
        assert texts == ["IByy = 12.9 past IBxx + IBzz"] * 2
    assert not [w for w in recwarn if issubclass(w.category, VelosimWarning)]


def test_other_warnings_pass_through_once_per_process():
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("always")
        for _ in range(3):          # three designs whose bicycle file issues the same note
            with recorded_warnings() as texts:
                _issue((VelosimNote, "ignored the sub-part entries of test_once"),
                       (VelosimWarning, "a warning"))
            assert texts == ["a warning"]
    notes = [w for w in shown if issubclass(w.category, VelosimNote)]
    assert [str(w.message) for w in notes] == ["ignored the sub-part entries of test_once"]
    assert not [w for w in shown if issubclass(w.category, VelosimWarning)]


def test_the_texts_are_kept_when_the_block_raises():
    with pytest.raises(ParameterError):     # a refused design: what was warned is still known
        with recorded_warnings() as texts:
            _issue((VelosimWarning, "before the refusal"))
            raise ParameterError("mB", -1.0, "a positive mass in kg")
    assert texts == ["before the refusal"]
