"""Reading degradation data from ``unit,time,value[,covariates...]`` CSV files.

Overview
--------
:func:`load_degradation_csv` reads the tidy layout of the published degradation data sets
(see :mod:`wearfilter.fleet.data`), optionally with covariate columns.  A file that is
clean is parsed by pandas' C reader and checked with array operations (O(readings)); any
problem sends it through the strict line-by-line reader, whose error names the file, the
line and the cell.  Nothing is repaired silently.

The recommended import is::

    from wearfilter.fleet import load_degradation_csv
"""

from __future__ import annotations

import csv
import io
import math
import os
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from wearfilter.fleet.data import REQUIRED_COLUMNS, DegradationData, DegradationDataWarning

__all__ = ["load_degradation_csv"]




def _parse_number(text: str, what: str, line: int, where: str) -> float:
    try:
        x = float(text)
    except ValueError:
        shown = repr(text) if text.strip() else "an empty cell"
        raise ValueError(
            f"{where} line {line}: {what} is {shown}: expected a number"
        ) from None
    if not math.isfinite(x):
        raise ValueError(f"{where} line {line}: {what} is {x!r}: expected a finite number")
    return x


def load_degradation_csv(
    path: str | os.PathLike,
    *,
    threshold: float | None = None,
    covariates: Sequence[str] = (),
    warn: bool = True,
) -> DegradationData:
    """Read a ``unit,time,value`` CSV file of degradation paths.

    Parameters
    ----------
    path : str or path-like
        CSV file (UTF-8, optional byte-order mark) with a header row naming at least the
        columns ``unit``, ``time`` and ``value`` (any order, case-insensitive; extra columns
        are ignored).  Blank lines are skipped.
    threshold : float, optional
        Failure threshold [value unit], stored on the result.
    covariates : sequence of str
        Names of extra numeric columns to keep as covariates (case-insensitive), e.g.
        ``("temp_C", "load_g")``: constant within a unit or varying with time.
    warn : bool
        Issue the single-reading warning (a study that leaves such units out warns itself).

    Returns
    -------
    DegradationData
        Units in order of first appearance, labels as strings.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        Naming the file (and the line, 1-based, counting the header) if the file is empty,
        cannot be decoded or parsed as CSV, lacks a required column, has a row with a missing,
        non-numeric, NaN or infinite time or value, an empty unit label, or a time that repeats
        or decreases within a unit.

    Warns
    -----
    DegradationDataWarning
        If some unit has a single reading.

    Examples
    --------
    >>> data = load_degradation_csv("gaas_laser.csv", threshold=10.0)  # doctest: +SKIP
    >>> data.failed_units  # doctest: +SKIP
    ['101', '106', '110']
    """
    p = Path(path)
    where = f"file {str(p)!r}"
    cov_names = tuple(str(c).strip() for c in covariates)
    data = _fast_read(p, threshold, cov_names)
    if data is None:
        data = _strict_read(p, where, threshold, cov_names)
    single = data.single_reading_units
    if single and warn:
        warnings.warn(
            f"{where}: {len(single)} unit(s) with a single reading: {single[:10]}",
            DegradationDataWarning,
            stacklevel=2,
        )
    return data


def _strict_read(p: Path, where: str, threshold, cov_names: tuple) -> DegradationData:
    """The line-by-line reader (precise error messages)."""
    wanted = REQUIRED_COLUMNS + tuple(c.lower() for c in cov_names)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{where} is corrupt: cannot decode it as UTF-8 text ({exc})") from None
    if "\x00" in text:
        raise ValueError(f"{where} is corrupt: it contains NUL bytes (not a text CSV file)")
    reader = csv.reader(io.StringIO(text, newline=""))
    header: list[str] | None = None
    header_line = 0
    cols: dict[str, int] = {}
    by_unit: dict[str, tuple[list[float], list[float], list[int], list[list[float]]]] = {}
    try:
        for row in reader:
            line = reader.line_num
            if not any(cell.strip() for cell in row):
                continue  # blank line
            if header is None:
                header = [c.strip().lower() for c in row]
                header_line = line
                for c in wanted:
                    if c not in header:
                        what = "required" if c in REQUIRED_COLUMNS else "covariate"
                        raise ValueError(
                            f"{where} is missing {what} column {c!r}: expected a header "
                            f"with {', '.join(wanted)}; found {row!r} on line {line}"
                        )
                    if header.count(c) > 1:
                        raise ValueError(f"{where} line {line}: column {c!r} appears twice")
                cols = {c: header.index(c) for c in wanted}
                continue
            if len(row) != len(header):
                raise ValueError(
                    f"{where} line {line}: {len(row)} fields, expected {len(header)} "
                    f"(as in the header on line {header_line})"
                )
            unit = row[cols["unit"]].strip()
            if not unit:
                raise ValueError(f"{where} line {line}: unit is empty: expected a unit label")
            t = _parse_number(row[cols["time"]], "time", line, where)
            v = _parse_number(row[cols["value"]], "value", line, where)
            cv = [_parse_number(row[cols[c.lower()]], f"covariate {c!r}", line, where)
                  for c in cov_names]
            ts, vs, lines, cs = by_unit.setdefault(unit, ([], [], [], []))
            if ts and t <= ts[-1]:
                kind = "repeats" if t == ts[-1] else "decreases"
                raise ValueError(
                    f"{where} line {line}: time {kind} within unit {unit!r} ({ts[-1]!r} on line "
                    f"{lines[-1]}, then {t!r}): expected strictly increasing times within a unit"
                    + ("; duplicate readings are not allowed" if kind == "repeats" else "")
                )
            ts.append(t)
            vs.append(v)
            lines.append(line)
            cs.append(cv)
    except csv.Error as exc:
        raise ValueError(f"{where} is corrupt: CSV parse error near line "
                         f"{reader.line_num}: {exc}") from None
    if header is None:
        raise ValueError(f"{where} is empty: expected a header 'unit,time,value' and data rows")
    if not by_unit:
        raise ValueError(f"{where} has a header but no data rows: expected at least one unit")
    return _build(by_unit, threshold, p, cov_names)


def _build(by_unit: dict, threshold, p: Path, cov_names: tuple) -> DegradationData:
    if cov_names:
        paths = {u: (ts, vs, np.array(cs, dtype=float).reshape(len(ts), len(cov_names)))
                 for u, (ts, vs, _, cs) in by_unit.items()}
    else:
        paths = {u: (ts, vs) for u, (ts, vs, _, _) in by_unit.items()}
    return DegradationData(paths, threshold=threshold, source=str(p),
                           covariate_names=cov_names)


def _fast_read(p: Path, threshold, cov_names: tuple) -> DegradationData | None:
    """pandas' C reader with array checks; None if anything is unusual (then the strict
    reader runs and names the problem)."""
    try:
        df = pd.read_csv(p, dtype=str, encoding="utf-8-sig", skip_blank_lines=True,
                         keep_default_na=False, engine="c")
    except Exception:  # noqa: BLE001 - any trouble: the strict reader explains it
        return None
    cols = {str(c).strip().lower(): c for c in df.columns}
    wanted = REQUIRED_COLUMNS + tuple(c.lower() for c in cov_names)
    if len(cols) != len(df.columns) or any(c not in cols for c in wanted) or df.empty:
        return None
    units = df[cols["unit"]].str.strip()
    num = {}
    for c in wanted[1:]:
        x = pd.to_numeric(df[cols[c]].str.strip(), errors="coerce").to_numpy(dtype=float)
        if not np.all(np.isfinite(x)):
            return None
        num[c] = x
    if (units == "").any():
        return None
    codes, uniq = pd.factorize(units, sort=False)
    order = np.argsort(codes, kind="stable")
    counts = np.bincount(codes, minlength=len(uniq))
    t = num["time"][order]
    same = codes[order][1:] == codes[order][:-1]
    if np.any(np.diff(t)[same] <= 0):
        return None
    bounds = np.cumsum(counts)[:-1]
    v = num["value"][order]
    ts, vs = np.split(t, bounds), np.split(v, bounds)
    if cov_names:
        c = np.column_stack([num[n.lower()] for n in cov_names])[order]
        cs = np.split(c, bounds)
        paths = {str(u): (ts[i], vs[i], cs[i]) for i, u in enumerate(uniq)}
    else:
        paths = {str(u): (ts[i], vs[i]) for i, u in enumerate(uniq)}
    return DegradationData(paths, threshold=threshold, source=str(p),
                           covariate_names=cov_names)
