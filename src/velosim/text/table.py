"""Delimited text tables (CSV and its cousins): one reader and one dialect rule for velosim.

Road profiles (``velosim roads import``), measured accelerations (``velosim comfort
evaluate``) and recorded rider inputs are all read here, so a file that one command reads the
others read the same way.

The dialect rule, decided once per file from its first content line (quoted text aside):

- a ``;`` in it: fields separated by ``;``, and a ``,`` inside a number is the decimal mark
  (the European spreadsheet export, ``0,25;1,5``);
- else a ``,``: comma-separated;
- else a tab: tab-separated;
- else runs of spaces (and tabs) separate fields, and a unit in brackets after a header name
  stays with it (``distance (m)   elevation (mm)``).

Fields may be quoted as the ``csv`` module quotes them (``"time, s"``); empty fields at the
end of a line (a trailing delimiter) are dropped. Blank lines and lines
whose first character (after spaces) is ``#`` are comments, kept with their line numbers for
the readers that carry metadata in them. Numbers are plain ASCII decimal
(``velosim.text.numbers``). A header is the first content line when any of its fields is not
a number.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass, field

import numpy as np

from velosim.errors import DataFileError
from velosim.text.numbers import DECIMAL, is_decimal, parse_decimal

_QUOTED = re.compile(r'"[^"]*"')
#: Lines of plain decimals (``velosim.text.numbers.DECIMAL``), one a line.
_DECIMAL_LINES = re.compile(rf"(?:{DECIMAL.pattern}\n)*{DECIMAL.pattern}")
_BRACKET_AFTER_SPACE = re.compile(r"\s+([\[(])")
_NAME_UNIT = re.compile(r"\s*([A-Za-z]+)\s*"
                        r"(?:[\[(]\s*([^\])]+?)\s*[\])]|_([A-Za-z]+)|,\s*([^,]+?))?\s*")


def header_unit(name: str) -> tuple[str, str | None]:
    """A header field's name and unit: ``'elevation [mm]'``, ``'elevation (mm)'``,
    ``'elevation_mm'`` and ``'elevation, mm'`` (as a quoted CSV header writes it) all give
    ``('elevation', 'mm')``; a name without a unit gives ``(name, None)``. Names are lower
    case."""
    m = _NAME_UNIT.fullmatch(name)
    if not m:
        return name.strip().lower(), None
    return m.group(1).lower(), (m.group(2) or m.group(3) or m.group(4))


@dataclass
class Table:
    """The fields of a delimited text, by line (see the module docstring for the dialect).

    Attributes
    ----------
    source : str
        The file name, for messages.
    delimiter : str
        ``";"``, ``","``, ``"\\t"`` or ``" "`` (runs of spaces).
    header : list of str or None
        The header's field names, stripped and unquoted (None: no header line).
    header_line : int or None
        Its line number (1-based).
    rows : list of list of str
        The data rows' fields, stripped.
    lines : list of int
        The line number of each row.
    comments : list of (int, str)
        Comment lines (stripped) with their line numbers.
    """

    source: str
    delimiter: str
    header: list[str] | None
    header_line: int | None
    rows: list[list[str]] = field(default_factory=list)
    lines: list[int] = field(default_factory=list)
    comments: list[tuple[int, str]] = field(default_factory=list)

    @property
    def decimal_comma(self) -> bool:
        """True when a comma inside a number is its decimal mark (``;``-separated files)."""
        return self.delimiter == ";"

    def number(self, k: int, j: int, what: str) -> float:
        """Field ``j`` of row ``k`` as a number; ``what`` names it in the error.

        Raises
        ------
        DataFileError
            Naming the file, the line, the field and the reason (missing, not plain decimal,
            too large for a double).
        """
        row = self.rows[k]
        if j >= len(row) or row[j] == "":
            raise DataFileError(self.source, f"{what}: no value", self.lines[k])
        token = row[j].replace(",", ".") if self.decimal_comma else row[j]
        try:
            return parse_decimal(token)
        except ValueError as exc:
            raise DataFileError(self.source, f"{what}: {row[j]!r} is {exc}",
                                self.lines[k]) from None

    def column(self, j: int, what: str) -> np.ndarray:
        """Field ``j`` of every row as numbers (float64).

        One regular-expression match checks the whole column and NumPy converts it; only a
        column with a bad field is read field by field, for the error naming its line.
        """
        tokens = [row[j] if j < len(row) else "" for row in self.rows]
        if self.decimal_comma:
            tokens = [t.replace(",", ".") for t in tokens]
        if tokens and _DECIMAL_LINES.fullmatch("\n".join(tokens)) is not None:
            values = np.array(tokens, dtype=np.float64)
            if np.all(np.isfinite(values)):
                return values
        return np.array([self.number(k, j, what) for k in range(len(self.rows))],
                        dtype=np.float64)


def dialect_of(line: str) -> str:
    """The delimiter the dialect rule gives for a file whose first content line is ``line``."""
    bare = _QUOTED.sub("", line)
    for delimiter in (";", ",", "\t"):
        if delimiter in bare:
            return delimiter
    return " "


def _split_lines(lines: list[str], delimiter: str) -> list[list[str]]:
    """Each line's fields (one ``csv`` reader over all the lines, each line one record)."""
    if delimiter == " ":
        lines = [_BRACKET_AFTER_SPACE.sub(r"\1", " ".join(line.split())) for line in lines]
    out = []
    for line in lines:
        # a line is one record whatever its quotes: an unbalanced quote cannot swallow the
        # next lines
        parts = next(csv.reader((line,), delimiter=delimiter, skipinitialspace=True), []) \
            if '"' in line else line.split(delimiter)
        fields = [p.strip() for p in parts]
        while fields and fields[-1] == "":  # a trailing delimiter, as some exports write
            fields.pop()
        out.append(fields)
    return out


def _is_number(token: str, decimal_comma: bool) -> bool:
    return is_decimal(token.replace(",", ".") if decimal_comma else token)


def read_table(text: str, source: str, header: str = "optional") -> Table:
    """Split ``text`` into fields by the dialect rule.

    Parameters
    ----------
    text : str
        The file's content.
    source : str
        Its name, for messages.
    header : {"optional", "required", "none"}
        Whether the first content line is a header: when any of its fields is not a number
        (``"optional"``), always (``"required"``), never (``"none"``).

    Raises
    ------
    DataFileError
        No content line at all.
    """
    if header not in ("optional", "required", "none"):
        raise ValueError(f"header={header!r}")
    content: list[tuple[int, str]] = []
    comments: list[tuple[int, str]] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        stripped = raw.strip()
        if stripped.startswith("#"):
            comments.append((number, stripped))
        elif stripped:
            content.append((number, stripped))
    if not content:
        raise DataFileError(source, "no data: the file is empty or holds only comments")
    table = Table(source, dialect_of(content[0][1]), None, None, comments=comments)
    for (number, _), fields in zip(content, _split_lines([c[1] for c in content],
                                                         table.delimiter), strict=True):
        if number == content[0][0] and (header == "required" or (header == "optional" and not all(
                _is_number(f, table.decimal_comma) for f in fields))):
            table.header = fields
            table.header_line = number
            continue
        table.rows.append(fields)
        table.lines.append(number)
    return table
